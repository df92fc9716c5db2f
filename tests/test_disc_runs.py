"""A disc robot's runs (issue 31): the baselines read the radius from the prompt, the loop,
the tracks and the site's maps know it, and a point robot's are unchanged."""

from __future__ import annotations

from fractions import Fraction

import pytest

from benchmark.checker import check_path, parse_path
from benchmark.hints.bundle import build_hints
from benchmark.problems.suites import get_problem, load_suite
from benchmark.prompts.render import render_feedback, render_initial
from benchmark.providers.prompt_reader import read_feedback, read_problem
from benchmark.site import svg
from benchmark.site.tracks import standard_track, track_of

F = Fraction


def test_the_prompt_reader_reads_the_radius_back():
    for problem in load_suite("handcrafted-r"):
        read = read_problem(render_initial(problem, workspace=True, image=False))
        assert read.radius == problem.radius
        assert read.obstacles == problem.obstacles
    assert read_problem(render_initial(get_problem("easy"), workspace=True, image=False)
                        ).radius == 0


def test_the_prompt_reader_reads_a_disc_robots_feedback():
    problem = get_problem("easy-disc")
    path = parse_path("[[0.5, 0.5], [3, 0.5], [6.5, 0.5], [4.5, 4.5]]")
    verdict = check_path(problem, path)
    hints = build_hints(problem, ("collision",), 3, path, verdict, None)
    reading = read_feedback(render_feedback(problem, hints, workspace=True, image=False,
                                            self_contained=True))
    assert reading is not None
    assert reading.collisions == [(c.segment + 1, [h.obstacle + 1 for h in c.hits])
                                  for c in verdict.collisions]
    assert reading.outside == [i + 1 for i in verdict.outside_workspace] and reading.outside


@pytest.mark.parametrize("suite", ["handcrafted-r", "random-r"])
def test_the_oracle_baseline_solves_every_disc_problem_from_the_prompt_alone(suite, tmp_path):
    import json

    from benchmark.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["run", "--model", "baseline:oracle", "--suite", suite, "--trials", "1",
              "--out", str(tmp_path / suite), "--quiet"])
    assert exc.value.code == 0
    episodes = json.loads((tmp_path / suite / "run.json").read_text())["episodes"]
    assert len(episodes) == len(load_suite(suite))
    assert all(e["outcome"] == "success" and e["N"] == 1 for e in episodes)
    assert all(e["radius"] in ("0.1", "0.25", "0.5", "1") for e in episodes)


def test_a_disc_track_carries_the_radii_and_a_point_track_does_not():
    point = standard_track("random")
    assert point.get("radius") is None and "radius" not in dict(point.settings)
    disc = standard_track("random-r")
    assert disc.get("radius") == "0.1,0.25,0.5,1"
    ids = [p.id for p in load_suite("random-r")]
    from benchmark.geometry.decimal_text import decimal_text
    from benchmark.problems.suites import suite_hash

    radii = [decimal_text(p.radius) for p in load_suite("random-r")]  # as episodes store them
    manifest = {"suites": {"random-r": suite_hash("random-r")}, "benchmark_version": "1"}
    ran = track_of({}, manifest, "random-r", ids, radii)
    assert ran.get("radius") == "0.1,0.25,0.5,1"
    assert ran == disc


def test_a_disc_map_draws_the_band_and_the_swept_disc_and_a_point_map_does_not():
    point, disc = get_problem("easy"), get_problem("easy-disc")
    path = parse_path("[[0.5, 0.5], [4.5, 4.5]]")
    assert 'class="band"' not in svg.base_defs(point)
    assert 'class="swept"' not in svg.map_svg(point, proposals=[path])
    assert svg.base_defs(disc).count('class="band"') == len(disc.obstacles)
    swept = svg.map_svg(disc, proposals=[path])
    assert 'class="swept" stroke-width="2"' in swept  # 2r in problem units (r = 1)


# --- a point robot's runs are what they were ------------------------------------------------

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


@pytest.mark.parametrize("run", [
    # Point robots: every prompt, hint and image is re-derived by the replay and must match
    # the recorded exchange byte for byte, and every score its stored one, so the disc
    # robot's additions changed nothing for r = 0 (between them these two runs use every hint
    # kind, the image included, and both answer formats).
    "baseline-greedy-all", "smollm2-135m-json-collision-handcrafted",
    # The disc robot's shipped runs.
    "baseline-oracle-disc-all", "baseline-straight-disc-collision", "baseline-greedy-disc-all"])
def test_shipped_runs_replay_byte_for_byte(run, capsys):
    from benchmark.cli import main

    folder = ROOT / "cassettes" / run
    if not folder.is_dir():
        pytest.skip(f"{folder} is not in this checkout")
    with pytest.raises(SystemExit) as exc:
        main(["verify", str(folder)])
    assert exc.value.code == 0, capsys.readouterr().err


# --- fine-tuning data for a disc robot -------------------------------------------------------

def test_finetune_data_for_a_disc_robot_states_the_radius_and_answers_validly():
    import json

    from benchmark.finetune.dataset import build_dataset
    from benchmark.geometry.numbers import loads_exact
    from benchmark.problems.io import problem_from_dict
    from benchmark.prompts.answer_formats import parse_answer

    files = build_dataset(10, 3, robot="disc", val_fraction="0")
    manifest = json.loads(files["dataset.json"])
    assert manifest["name"] == "ft-10-seed3-disc"
    lines = [json.loads(line) for line in files["train.jsonl"].decode().splitlines()]
    for row, line in zip(manifest["examples"], lines, strict=True):
        problem = problem_from_dict(loads_exact(files[row["problem"]].decode()), row["problem"])
        assert problem.radius in (F("0.1"), F("0.25"), F("0.5"), F(1))
        user, assistant = line["messages"][0]["content"], line["messages"][1]["content"]
        assert user == render_initial(problem, workspace=True, image=False)
        path = parse_answer(assistant, "text")
        assert check_path(problem, path).valid and check_path(problem, path, engine="z3").valid


def test_finetune_data_refuses_a_disc_robot_with_varied_endpoints():
    from benchmark.errors import BadInputError
    from benchmark.finetune.dataset import build_dataset

    with pytest.raises(BadInputError, match="--robot disc"):
        build_dataset(10, 0, robot="disc", endpoints="varied")
