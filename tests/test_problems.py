"""Problem files: validation on load, exact parsing, canonical writing and the shipped suites.

Reads: edge cases (validation, exactness, canonical form), tables over every shipped file,
then properties of random problems.
"""

from __future__ import annotations

import json
import re
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from shapes import (
    COLLINEAR,
    NON_CONVEX,
    SQUARE_OBSTACLE,
    TRIANGLE,
    TWO_VERTICES,
    UNIT_SQUARE,
    UNIT_SQUARE_CW,
    box,
    problem_dict,
)
from shared_data import REFERENCE, skip_reason
from strategies import problems

from benchmark.errors import ProblemFileError, UnknownProblemError
from benchmark.geometry.numbers import NumberError, format_decimal, loads_exact, to_fraction
from benchmark.geometry.polygon import contains_point, signed_area2
from benchmark.problems.io import (
    dump_problem,
    dumps_canonical,
    load_problem,
    problem_from_dict,
    problem_to_dict,
)
from benchmark.problems.model import SUITES
from benchmark.problems.suites import DATA_DIR, all_ids, get_problem, suite_ids

SHIPPED_FILES = sorted(DATA_DIR.glob("*/*.json"))
SHIPPED_PROBLEM_FILES = [f for f in SHIPPED_FILES if f.name != "index.json"]


def write(tmp_path: Path, doc: dict, name: str = "problem.json") -> Path:
    path = tmp_path / name
    path.write_text(dumps_canonical(doc) + "\n")
    return path


# --- validation: errors name the file, the polygon and the reason --------------------------
def test_a_non_convex_obstacle_is_named_with_the_file(tmp_path):
    path = write(tmp_path, problem_dict([SQUARE_OBSTACLE, TRIANGLE, NON_CONVEX]))
    with pytest.raises(ProblemFileError) as err:
        load_problem(path)
    assert str(err.value) == f"{path}: obstacle 3 is not convex"


def test_a_polygon_needs_three_vertices(tmp_path):
    path = write(tmp_path, problem_dict([SQUARE_OBSTACLE], goal=TWO_VERTICES))
    with pytest.raises(ProblemFileError, match=r"problem\.json: goal has 2 vertices; .*at least 3"):
        load_problem(path)


def test_a_polygon_of_zero_area_is_refused(tmp_path):
    path = write(tmp_path, problem_dict([COLLINEAR]))
    with pytest.raises(ProblemFileError, match="obstacle 1 has zero area"):
        load_problem(path)


def test_a_repeated_vertex_is_refused():
    doc = problem_dict([[(0, 0), (1, 0), (1, 1), (1, 0)]])
    with pytest.raises(ProblemFileError, match="obstacle 1 vertex 4 repeats vertex 2"):
        problem_from_dict(doc)


def test_clockwise_input_is_normalised_to_counter_clockwise():
    problem = problem_from_dict(problem_dict([UNIT_SQUARE_CW], init=UNIT_SQUARE_CW))
    for poly in (problem.init, problem.obstacles[0]):
        assert signed_area2(poly.vertices) > 0
        assert set(poly.vertices) == {(Fraction(x), Fraction(y)) for x, y in UNIT_SQUARE}


@pytest.mark.parametrize(("doc_change", "message"), [
    ({"schema_version": 2}, "schema_version 2 is not supported"),
    ({"id": "Bad Id"}, "must match"),
    ({"obstacles": {}}, "obstacles must be a list"),
    ({"workspace": [[0, 0], [1, 0], [1]]}, "workspace vertex 3 is not an"),
    ({"source": ["notes"]}, "source must be an object"),
    ({"difficulty": 3}, "difficulty must be an object or null"),
])
def test_malformed_documents_are_refused_with_the_reason(doc_change, message):
    doc = problem_dict([SQUARE_OBSTACLE]) | doc_change
    with pytest.raises(ProblemFileError, match=message):
        problem_from_dict(doc, "file.json")


def test_a_missing_key_is_named():
    doc = problem_dict([SQUARE_OBSTACLE])
    del doc["goal"]
    with pytest.raises(ProblemFileError, match="missing key.*goal"):
        problem_from_dict(doc)


# --- exact parsing: a float is never used ----------------------------------------------
def test_numbers_are_parsed_as_the_exact_decimals_they_spell(tmp_path):
    # Written as bare JSON numbers; a float reader would turn 0.1 into 0.1000000000000000055...
    doc = problem_dict([box(Decimal("0.1"), Decimal("0.2"), Decimal("0.3"),
                            Decimal("0.30000000000000000001"))])
    path = write(tmp_path, doc)
    assert "0.30000000000000000001]" in path.read_text()
    obstacle = load_problem(path).obstacles[0]
    assert (Fraction(1, 10), Fraction(2, 10)) in obstacle.vertices
    assert max(y for _, y in obstacle.vertices) == Fraction(30000000000000000001, 10**20)
    assert all(type(c) is Fraction for v in obstacle.vertices for c in v)


def test_the_json_reader_never_makes_a_float():
    data = loads_exact('{"a": [0.1, 1e-7, 2, -0.0]}')
    assert [type(v) for v in data["a"]] == [Decimal, Decimal, int, Decimal]
    with pytest.raises(NumberError):
        loads_exact("[NaN]")


def test_a_binary_float_in_a_document_is_refused():
    with pytest.raises(ProblemFileError, match="binary float"):
        problem_from_dict(problem_dict([[(0.5, 0), (1, 0), (1, 1)]]))
    with pytest.raises(NumberError, match="binary float"):
        to_fraction(0.1)


# --- canonical writing ------------------------------------------------------------------
@pytest.mark.parametrize(("value", "text"), [
    (Decimal("1.50"), "1.5"),
    (Decimal("2.000"), "2"),
    (Decimal("1E-7"), "0.0000001"),
    (Decimal("1E+6"), "1000000"),
    (Decimal("-0"), "0"),
    (Decimal("-0.000"), "0"),
    (Fraction(-1, 8), "-0.125"),
    (Fraction(123456789, 1000), "123456.789"),
    (7, "7"),
])
def test_numbers_are_written_as_the_shortest_exact_decimal(value, text):
    assert dumps_canonical([value]) == f"[{text}]"


def test_a_non_terminating_fraction_is_never_written_as_a_decimal():
    with pytest.raises(NumberError):
        format_decimal(Fraction(1, 3))


def test_problem_files_have_sorted_keys_and_a_trailing_newline():
    doc = problem_dict([box(Decimal("2.50"), Decimal("-0"), 3, Decimal("1E+1"))])
    text = dump_problem(problem_from_dict(doc))
    assert text.endswith("}\n") and not text.endswith("\n\n")
    keys = [line.split('"')[1] for line in text.splitlines() if line.startswith('  "')]
    assert keys == sorted(keys)
    assert "[2.5, 0]" in text and "[3, 10]" in text
    assert re.search(r"\d[eE][+-]?\d", text) is None and "-0" not in text


@pytest.mark.parametrize("path", SHIPPED_PROBLEM_FILES, ids=lambda p: p.stem)
def test_every_shipped_problem_file_round_trips_byte_identically(path):
    assert dump_problem(load_problem(path)) == path.read_text()


@pytest.mark.parametrize("suite", [s for s in SUITES if (DATA_DIR / s / "index.json").exists()])
def test_every_suite_index_is_canonical_and_lists_its_files(suite):
    index = DATA_DIR / suite / "index.json"
    data = loads_exact(index.read_text())
    assert dumps_canonical(data) + "\n" == index.read_text()
    assert data["suite"] == suite and data["schema_version"] == 1
    on_disk = {p.stem for p in (DATA_DIR / suite).glob("*.json")} - {"index"}
    assert sorted(data["problems"]) == sorted(on_disk)


@pytest.mark.parametrize("path", SHIPPED_PROBLEM_FILES, ids=lambda p: p.stem)
def test_every_shipped_file_is_named_by_its_id_and_suite(path):
    problem = load_problem(path)
    assert (problem.id, problem.suite) == (path.stem, path.parent.name)


# --- shipped suites -------------------------------------------------------------------
@pytest.mark.parametrize(("pid", "warnings"), [
    ("spiral", ("goal set touches or overlaps obstacle(s) 3, 4, 5",)),
    ("canyon", ("init set touches or overlaps obstacle(s) 1, 2",
                "goal set touches or overlaps obstacle(s) 1, 2")),
])
def test_spiral_and_canyon_load_with_warnings_not_errors(pid, warnings):
    assert get_problem(pid).warnings == warnings


def test_the_handcrafted_suite_is_the_papers_ten_in_order():
    assert suite_ids("handcrafted") == ["box-boundary", "easy", "wall", "box", "canyon",
                                        "diagonal-wall", "curve", "spiral", "maze", "scots"]


def test_ids_are_unique_across_suites():
    ids = [pid for suite in SUITES for pid in suite_ids(suite)]
    assert len(ids) == len(set(ids)) == len(all_ids())


def test_paper_random_problems_carry_their_paper_key():
    keys = [get_problem(pid).source["paper_key"] for pid in suite_ids("paper-random")]
    # 63 from the framework's problem files and 36 recovered from the runs' prompts: 99 of the
    # paper's 100 (5_Obstacles/random_env_15 is lost).
    assert len(keys) == len(set(keys)) == 99
    assert "5_Obstacles/random_env_15" not in keys
    recovered = [get_problem(pid) for pid in suite_ids("paper-random")
                 if "recovered" in get_problem(pid).source]
    assert len(recovered) == 36
    [probable] = [p for p in recovered if "probable" in p.source]
    assert probable.id == "paper-k3-00" and probable.name.endswith("(probable)")


def _same_polygon(ours, theirs) -> bool:  # type: ignore[no-untyped-def]
    """The same vertex cycle, whatever the rotation or direction it was written in."""
    ring = [tuple(v) for v in ours]
    target = [(Fraction(str(x)), Fraction(str(y))) for x, y in theirs]
    n = len(ring)
    if n != len(target):
        return False
    rotations = [ring[i:] + ring[:i] for i in range(n)]
    return any(r in (target, target[::-1]) for r in rotations)


@pytest.mark.skipif(not (REFERENCE / "paper_random_recovered.json").is_file(),
                    reason=skip_reason(REFERENCE / "paper_random_recovered.json"))
def test_paper_random_is_every_instance_the_reference_gives():
    known = json.loads((REFERENCE / "paper_random.json").read_text())
    recovered = json.loads((REFERENCE / "paper_random_recovered.json").read_text())
    reference = {k: v for d in (known, recovered) for k, v in d.items() if k != "_meta"}
    assert len(reference) == 99
    by_key = {get_problem(pid).source["paper_key"]: get_problem(pid)
              for pid in suite_ids("paper-random")}
    assert set(by_key) == set(reference)
    for key, entry in reference.items():
        problem = by_key[key]
        assert _same_polygon(problem.init.vertices, entry["init"]), key
        assert _same_polygon(problem.goal.vertices, entry["goal"]), key
        assert len(problem.obstacles) == len(entry["obstacles"]) == int(key[0]), key
        for mine, theirs in zip(problem.obstacles, entry["obstacles"], strict=True):
            assert _same_polygon(mine.vertices, theirs), key
        # Every one validates: convex obstacles, start and goal inside the workspace.
        for region in (problem.init, problem.goal):
            assert all(contains_point(problem.workspace, v) for v in region.vertices), key


@pytest.mark.parametrize(("wrong", "closest"), [
    ("mazes", "maze"),
    ("spirl", "spiral"),
    ("paper-k1-3", "paper-k1-13, paper-k1-03"),
])
def test_an_unknown_id_lists_the_closest_ids(wrong, closest):
    with pytest.raises(UnknownProblemError, match=f"unknown problem '{wrong}'; closest: {closest}"):
        get_problem(wrong)


def test_an_unknown_id_with_nothing_close_still_says_where_to_look():
    with pytest.raises(UnknownProblemError, match="hintbench problems list"):
        get_problem("zzzz")


# --- properties -----------------------------------------------------------------------------
@given(problems())
def test_random_problems_round_trip_byte_identically(problem):
    text = dump_problem(problem)
    again = problem_from_dict(loads_exact(text))
    assert again == problem and dump_problem(again) == text


@given(problems(max_obstacles=2), st.integers(0, 5), st.booleans())
def test_vertex_order_does_not_change_the_problem(problem, shift, reverse):
    doc = problem_to_dict(problem)

    def reorder(vs):
        vs = vs[shift % len(vs):] + vs[:shift % len(vs)]
        return vs[::-1] if reverse else vs

    doc["obstacles"] = [reorder(o) for o in doc["obstacles"]]
    doc["init"] = reorder(doc["init"])
    again = problem_from_dict(doc)
    for before, after in zip((problem.init, *problem.obstacles), (again.init, *again.obstacles),
                             strict=True):
        assert set(after.vertices) == set(before.vertices)
        assert signed_area2(after.vertices) == signed_area2(before.vertices) > 0
