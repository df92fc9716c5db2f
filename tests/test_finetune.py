"""Fine-tuning data (`hintbench finetune-data`) and runs of fine-tuned models (`--fine-tuned-on`)."""

from __future__ import annotations

import base64
import hashlib
import json
from fractions import Fraction
from pathlib import Path

import pytest

from benchmark.checker import check_path
from benchmark.cli import main
from benchmark.finetune.dataset import (
    build_dataset,
    dataset_reference,
    derived_seed,
    estimate_tokens,
    obstacles_for,
    stratified_allocation,
    validation_size,
)
from benchmark.finetune.explain import explain
from benchmark.problems.io import load_problem
from benchmark.problems.model import SUITES
from benchmark.problems.suites import load_suite
from benchmark.prompts.parser import format_path, parse_response
from benchmark.prompts.render import render_initial, template_hash

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "datasets" / "ft-200-seed0"
FT_MODEL = "openai:ft:gpt-4o-2024-08-06:hintbench:baseline-oracle:abc123"


def manifest(folder: Path = SHIPPED) -> dict:
    return json.loads((folder / "dataset.json").read_text(encoding="utf-8"))


def lines(folder: Path, name: str) -> list[str]:
    text = (folder / name).read_text(encoding="utf-8")
    assert text == "" or text.endswith("\n")
    return text.splitlines()


def assert_chat_line(line: str) -> list[dict]:
    """One line of OpenAI's chat fine-tuning format, as hintbench writes it; returns messages."""
    doc = json.loads(line)
    assert isinstance(doc, dict) and set(doc) == {"messages"}
    messages = doc["messages"]
    assert isinstance(messages, list) and len(messages) >= 2
    for m in messages:
        assert isinstance(m, dict) and set(m) == {"role", "content"}
        assert m["role"] in ("system", "user", "assistant")
        content = m["content"]
        if isinstance(content, str):
            assert content.strip()
        else:  # text + image parts, user messages only
            assert m["role"] == "user" and isinstance(content, list) and content
            for part in content:
                assert part["type"] in ("text", "image_url")
                if part["type"] == "text":
                    assert set(part) == {"type", "text"} and part["text"].strip()
                else:
                    assert set(part) == {"type", "image_url"}
                    url = part["image_url"]["url"]
                    assert url.startswith("data:image/png;base64,")
                    assert base64.b64decode(url.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    roles = [m["role"] for m in messages if m["role"] != "system"]
    assert roles[-1] == "assistant" and "user" in roles
    assert all(a != b for a, b in zip(roles, roles[1:], strict=False))  # turns alternate
    return messages


# --- the shipped dataset ------------------------------------------------------------------------
# Every shipped dataset and the flags that write it (docs/finetune.md): the recipe's
# training data (issue 29) is shipped beside the paper-shaped one.
SHIPPED_DATASETS = {
    "ft-200-seed0": [],
    "ft-200-seed0-varied-fb1": ["--feedback-turns", "1", "--endpoints", "varied"],
}


@pytest.mark.parametrize("name", sorted(SHIPPED_DATASETS))
def test_the_command_regenerates_the_shipped_dataset_byte_for_byte(tmp_path, capsys, name):
    shipped_dir = ROOT / "datasets" / name
    out = tmp_path / name
    with pytest.raises(SystemExit) as exc:
        main(["finetune-data", "--count", "200", "--seed", "0", "--out", str(out), "--quiet",
              *SHIPPED_DATASETS[name]])
    assert exc.value.code == 0
    assert "180 train + 20 validation" in capsys.readouterr().out
    mine = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    shipped = sorted(p.relative_to(shipped_dir).as_posix() for p in shipped_dir.rglob("*")
                     if p.is_file())
    assert mine == shipped
    for rel in shipped:
        assert (out / rel).read_bytes() == (shipped_dir / rel).read_bytes(), rel


@pytest.mark.parametrize("name", ["train.jsonl", "validation.jsonl"])
def test_every_line_is_in_the_chat_fine_tuning_format(name):
    rows = lines(SHIPPED, name)
    assert rows
    for line in rows:
        messages = assert_chat_line(line)
        assert [m["role"] for m in messages] == ["user", "assistant"]
        assert json.dumps(json.loads(line), sort_keys=True, ensure_ascii=False,
                          separators=(",", ":")) == line  # canonical bytes


def test_each_line_is_the_exact_initial_prompt_and_a_solution_that_rechecks_valid():
    m = manifest()
    assert len(m["examples"]) == 200
    for row in m["examples"]:
        line = lines(SHIPPED, row["file"])[row["line"] - 1]
        user, assistant = (x["content"] for x in json.loads(line)["messages"])
        problem = load_problem(SHIPPED / row["problem"])
        assert user == render_initial(problem, workspace=True, image=False)
        path = parse_response(assistant)
        assert assistant == format_path(path)  # path-only: the answer line alone
        assert all((Fraction(c) * 100).denominator == 1 for p in path for c in p)  # <= 2 decimals
        assert check_path(problem, path, workspace_check=True).valid, row["problem"]
        assert len(path) - 1 == row["answer"]["segments"]
        assert row["tokens"] == {"user": estimate_tokens(user),
                                 "assistant": estimate_tokens(assistant),
                                 "total": estimate_tokens(user) + estimate_tokens(assistant)}


@pytest.mark.parametrize("name", sorted(SHIPPED_DATASETS))
def test_no_problem_coincides_with_a_problem_of_any_evaluation_suite(name):
    evaluation = {p.geometry_hash(): p.id for suite in SUITES for p in load_suite(suite)}
    assert len(evaluation) > 150  # handcrafted, random and paper-random all loaded
    files = sorted((ROOT / "datasets" / name / "problems").glob("*.json"))
    assert len(files) == 200
    hashes = [load_problem(f).geometry_hash() for f in files]
    assert not set(hashes) & set(evaluation)
    assert len(set(hashes)) == len(hashes)  # and none repeats inside the dataset


def test_the_manifest_maps_lines_to_problems_and_hashes_every_file():
    m = manifest()
    assert (m["kind"], m["name"], m["seed"], m["count"], m["style"]) == (
        "hintbench-finetune-dataset", "ft-200-seed0", 0, 200, "path-only")
    assert m["prompt"]["template_hash"] == template_hash()
    assert (m["prompt"]["protocol"], m["prompt"]["hints_preset"]) == ("paper", "text")
    on_disk = {p.relative_to(SHIPPED).as_posix() for p in SHIPPED.rglob("*") if p.is_file()}
    assert set(m["files"]) == on_disk - {"dataset.json"}
    for rel, digest in m["files"].items():
        assert hashlib.sha256((SHIPPED / rel).read_bytes()).hexdigest() == digest, rel
    seen = {(r["file"], r["line"]) for r in m["examples"]}
    assert seen == {(f, n) for f in ("train.jsonl", "validation.jsonl")
                    for n in range(1, len(lines(SHIPPED, f)) + 1)}
    assert sorted(r["example"] for r in m["examples"]) == list(range(200))
    assert {r["problem"] for r in m["examples"]} == {f for f in m["files"] if f.startswith("problems/")}
    for r in m["examples"]:
        problem = load_problem(SHIPPED / r["problem"])
        assert problem.n_obstacles == r["obstacles"] == obstacles_for(r["example"])
        assert problem.source["seed"] == derived_seed(0, r["obstacles"])
        assert problem.source["example"] == r["example"] and problem.suite == "finetune"
    val = [r for r in m["examples"] if r["file"] == "validation.jsonl"]
    assert len(val) == 20
    assert {k: sum(r["obstacles"] == k for r in val) for k in range(1, 11)} == dict.fromkeys(
        range(1, 11), 2)
    # The last examples of each obstacle count are the validation ones.
    assert sorted(r["example"] for r in val) == sorted(i for k in range(10) for i in (180 + k, 190 + k))


# --- the builder ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("count", "fraction", "expected"), [
    (200, "0.1", 20), (25, "0.1", 2), (35, "0.1", 4), (10, "0", 0), (7, "0.5", 4)])
def test_the_validation_size_is_the_rounded_product(count, fraction, expected):
    from decimal import Decimal

    assert validation_size(count, Decimal(fraction)) == expected


def test_the_stratified_allocation_is_proportional_and_exact():
    assert stratified_allocation({1: 20, 2: 20}, 4) == {1: 2, 2: 2}
    assert stratified_allocation({1: 3, 2: 3, 3: 2}, 3) == {1: 1, 2: 1, 3: 1}
    assert stratified_allocation({1: 3, 2: 2, 3: 2}, 1) == {1: 1, 2: 0, 3: 0}
    for sizes in ({k: 2 + (k % 3) for k in range(1, 11)}, {1: 1, 2: 0, 3: 5}):
        for n in range(sum(sizes.values())):
            alloc = stratified_allocation(sizes, n)
            assert sum(alloc.values()) == n
            assert all(0 <= alloc[k] <= sizes[k] for k in sizes)


def test_a_shorter_dataset_holds_the_same_first_problems():
    files = build_dataset(20, 0)
    for rel, data in files.items():
        if rel.startswith("problems/"):
            assert (SHIPPED / rel).read_bytes() == data, rel


def test_another_seed_gives_other_problems():
    a = {k for k in build_dataset(10, 1) if k.startswith("problems/")}
    assert all(k.startswith("problems/ft-s1-") for k in a)
    ours = {load_problem(SHIPPED / r["problem"]).geometry_hash()
            for r in manifest()["examples"] if r["example"] < 10}
    theirs = build_dataset(10, 1)
    m = json.loads(theirs["dataset.json"])
    assert not ours & {r["geometry_hash"] for r in m["examples"]}


def test_the_explained_style_is_deterministic_and_ends_with_the_same_answer():
    plain = build_dataset(10, 0, val_fraction="0")
    explained = build_dataset(10, 0, style="explained", val_fraction="0")
    assert explained == build_dataset(10, 0, style="explained", val_fraction="0")
    assert json.loads(explained["dataset.json"])["name"] == "ft-10-seed0-explained"
    for p_line, e_line in zip(plain["train.jsonl"].decode().splitlines(),
                              explained["train.jsonl"].decode().splitlines(), strict=True):
        answer = json.loads(p_line)["messages"][1]["content"]
        messages = assert_chat_line(e_line)
        text = messages[1]["content"]
        assert text.splitlines()[-1] == answer and parse_response(text) == parse_response(answer)
        assert text.count("new_path") == 1
        assert "Segment 1, from " in text and "so the path is valid." in text
        assert messages[0]["content"] == json.loads(p_line)["messages"][0]["content"]


def test_the_explanation_names_the_gap_and_the_corner():
    from benchmark.problems.io import problem_from_dict

    square = [[0, 0], [1, 0], [1, 1], [0, 1]]
    problem = problem_from_dict({
        "schema_version": 1, "id": "t", "suite": "test", "name": "t",
        "init": square, "goal": [[9, 0], [10, 0], [10, 1], [9, 1]],
        "workspace": [[-1, -5], [11, -5], [11, 5], [-1, 5]],
        "obstacles": [[[4, -2], [6, -2], [6, 2], [4, 2]], [[4, 3], [6, 3], [6, 4], [4, 4]]]})
    path = [(Fraction(1, 2), Fraction(1, 2)), (Fraction(4), Fraction(12, 5)),
            (Fraction(6), Fraction(12, 5)), (Fraction(19, 2), Fraction(1, 2))]
    assert check_path(problem, path).valid
    text = explain(problem, path)
    assert "would hit obstacle 1, so the path goes around it." in text
    assert ("Segment 2, from (4, 2.4) to (6, 2.4), goes through the gap between obstacle 2 on its "
            "left and obstacle 1 on its right.") in text
    assert "At (4, 2.4) the path turns right, rounding corner (4, 2) of obstacle 1." in text
    assert "At (6, 2.4) the path turns right, rounding corner (6, 2) of obstacle 1." in text


def test_a_preset_with_images_attaches_the_bare_map():
    from benchmark.hints.image import render_map

    files = build_dataset(2, 0, hints="all", val_fraction="0")
    m = json.loads(files["dataset.json"])
    assert m["name"] == "ft-2-seed0-hints-all" and m["prompt"]["images"] is True
    for row, line in zip(m["examples"], files["train.jsonl"].decode().splitlines(), strict=True):
        user = assert_chat_line(line)[0]["content"]
        problem = load_problem_bytes(files[row["problem"]])
        assert user[0]["text"] == render_initial(problem, workspace=True, image=True)
        png = base64.b64decode(user[1]["image_url"]["url"].split(",", 1)[1])
        assert png == render_map(problem, None).png
    # Without images the prompt does not depend on the preset.
    assert build_dataset(2, 0, hints="collision")["train.jsonl"] == \
        build_dataset(2, 0, hints="text")["train.jsonl"]


def load_problem_bytes(data: bytes):  # type: ignore[no-untyped-def]
    from benchmark.geometry.numbers import loads_exact
    from benchmark.problems.io import problem_from_dict

    return problem_from_dict(loads_exact(data.decode("utf-8")))


@pytest.mark.parametrize(("args", "message"), [
    (["--val-fraction", "1"], "--val-fraction must be at least 0 and below 1"),
    (["--val-fraction", "abc"], "is not a number"),
    (["--count", "0"], "--count must be between 1 and 10000"),
    (["--seed", "-1"], "--seed must be an integer"),
    (["--hints", "colour"], "--hints 'colour'"),
])
def test_bad_flags_get_one_error_line(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        main(["finetune-data", "--out", str(tmp_path / "d"), "--count", "3", *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("error: ")


def test_a_non_empty_folder_needs_force(tmp_path, capsys):
    out = tmp_path / "d"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(SystemExit) as exc:
        main(["finetune-data", "--count", "2", "--out", str(out), "--quiet"])
    assert exc.value.code == 2 and "use --force" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["finetune-data", "--count", "2", "--out", str(out), "--quiet", "--force"])
    assert exc.value.code == 0
    assert (out / "notes.txt").read_text() == "mine" and (out / "dataset.json").is_file()


# --- runs of fine-tuned models --------------------------------------------------------------------
def test_a_fine_tuned_model_records_and_replays_with_its_dataset(tmp_path, monkeypatch):
    from benchmark.providers.baseline_server import BaselineServer
    from benchmark.providers.retry import RetryPolicy
    from benchmark.recording.record import record_run
    from benchmark.recording.replay import replay_run
    from benchmark.runs.config import RunConfig
    from benchmark.verify import check_schema

    fast = RetryPolicy(max_retries=6, backoff_base_s=0.01, backoff_max_s=0.05,
                       retry_after_cap_s=0.05, timeout_s=0.6)
    ref = dataset_reference(SHIPPED)
    assert ref == {"dataset": "ft-200-seed0",
                   "sha256": hashlib.sha256((SHIPPED / "dataset.json").read_bytes()).hexdigest()}
    config = RunConfig(model=FT_MODEL, problems=("easy", "rand-k3-05"), trials=1, max_feedback=1,
                       fine_tuned_on=ref)
    with BaselineServer() as server:
        doc = record_run(config, run_id="ft", base_url=server.start(),
                         cassettes=tmp_path / "cassettes", out=tmp_path / "runs" / "ft", policy=fast)
    assert doc["status"] == "complete"
    assert [e["outcome"] for e in doc["episodes"]] == ["success", "success"]  # the oracle answers
    folder = tmp_path / "cassettes" / "ft"
    stored = json.loads((folder / "run.json").read_text())
    assert stored["config"]["fine_tuned_on"] == ref
    assert stored["recording"]["model_sent"] == FT_MODEL.split(":", 1)[1]
    check_schema(folder, stored)
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    replayed = replay_run(folder, out=tmp_path / "replay")  # the server is gone
    assert replayed["episodes"] == doc["episodes"] and replayed["config"]["fine_tuned_on"] == ref
    from benchmark.verify import verify_run

    assert verify_run(folder)["warnings"] == []  # the model reported is the ft: id sent


def test_record_cli_takes_fine_tuned_on_and_warns_without_it(tmp_path, capsys):
    from benchmark.providers.baseline_server import BaselineServer

    common = ["--model", FT_MODEL, "--problem", "easy", "--trials", "1", "--max-feedback", "0",
              "--cassettes", str(tmp_path / "c"), "--quiet"]
    with BaselineServer() as server:
        url = server.start()
        with pytest.raises(SystemExit) as exc:
            main(["record", *common, "--base-url", url, "--run-id", "with",
                  "--out", str(tmp_path / "r1"), "--fine-tuned-on", str(SHIPPED)])
        assert exc.value.code == 0
        assert "warning" not in capsys.readouterr().err
        with pytest.raises(SystemExit) as exc:
            main(["record", *common, "--base-url", url, "--run-id", "without",
                  "--out", str(tmp_path / "r2")])
        assert exc.value.code == 0
        assert "no --fine-tuned-on" in capsys.readouterr().err
    with_ref = json.loads((tmp_path / "c" / "with" / "run.json").read_text())["config"]
    without = json.loads((tmp_path / "c" / "without" / "run.json").read_text())["config"]
    assert with_ref["fine_tuned_on"] == dataset_reference(SHIPPED)
    assert "fine_tuned_on" not in without


def test_fine_tuned_on_must_name_a_dataset(tmp_path, capsys):
    (tmp_path / "dataset.json").write_text('{"kind": "something-else"}')
    with pytest.raises(SystemExit) as exc:
        main(["record", "--model", FT_MODEL, "--problem", "easy", "--run-id", "x",
              "--base-url", "http://127.0.0.1:9/v1", "--cassettes", str(tmp_path / "c"),
              "--fine-tuned-on", str(tmp_path), "--dry-run"])
    assert exc.value.code == 2
    assert "not a hintbench fine-tuning dataset manifest" in capsys.readouterr().err


def test_old_run_files_load_and_keep_their_exact_config():
    from benchmark.runs.config import RunConfig

    for run_json in sorted((ROOT / "cassettes").glob("*/run.json")):
        config = json.loads(run_json.read_text())["config"]
        # A run recorded before fine_tuned_on existed has no such key, and a fine-tuned one
        # has it; either way the config comes back exactly as it was written.
        assert RunConfig.from_json(config).to_json() == config, run_json


def test_a_malformed_fine_tuned_on_is_refused():
    from benchmark.errors import BadInputError
    from benchmark.runs.config import RunConfig

    with pytest.raises(BadInputError, match="fine_tuned_on"):
        RunConfig(model=FT_MODEL, fine_tuned_on={"dataset": "x", "sha256": "nope"})
