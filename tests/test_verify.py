"""`verify`: good runs pass; every tampering or unsafe submission is refused, with its reason."""

from __future__ import annotations

import gzip
import hashlib
import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from site_runs import unverified_copy

from benchmark.cassettes import canonical_json
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.sealing import read_verification, run_hash, seal_run
from benchmark.verify import VerifyError, verify_run

FAST = RetryPolicy(backoff_base_s=0.01, backoff_max_s=0.02, retry_after_cap_s=0.02, timeout_s=2)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("rec")
    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "wall"), trials=1,
                       max_feedback=3, hints=PRESETS["all"], preset="all")
    with BaselineServer() as server:
        record_run(config, run_id="good", base_url=server.start(), cassettes=tmp / "c",
                   out=tmp / "o", policy=FAST)
    return tmp / "c" / "good"


@pytest.fixture
def run(recorded, tmp_path) -> Path:
    return unverified_copy(recorded, tmp_path)


def blobs(run: Path, problem: str = "easy") -> tuple[Path, list[str], list[dict]]:
    cassette = run / problem / "trial-0.json.gz"
    refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]
    data = [json.loads(gzip.decompress((run / "interactions" / f"{r}.json.gz").read_bytes()))
            for r in refs]
    return cassette, refs, data


def rewrite(run: Path, cassette: Path, refs: list[str], index: int, interaction: dict) -> None:
    """Store an edited exchange under its new hash, point the cassette at it and, like a tidy
    forger, delete exchanges no cassette uses any more."""
    text = canonical_json(interaction).encode()
    sha = hashlib.sha256(text).hexdigest()
    (run / "interactions" / f"{sha}.json.gz").write_bytes(gzip.compress(text))
    refs = list(refs)
    refs[index] = sha
    cassette.write_bytes(gzip.compress(json.dumps(
        {"format": "hintbench-cassette", "version": 1, "interactions": refs}).encode()))
    used = set()
    for c in run.glob("*/trial-*.json.gz"):
        used.update(json.loads(gzip.decompress(c.read_bytes()))["interactions"])
    for blob in (run / "interactions").glob("*.json.gz"):
        if blob.name[: -len(".json.gz")] not in used:
            blob.unlink()


def is_verified(run: Path) -> bool:
    """The receipt in the run (verification.json) names the run's current hash. A receipt for
    the user only: the site never reads a status from it."""
    receipt = read_verification(run)
    return bool(receipt and receipt.get("run_hash") == run_hash(run))


def refused(run: Path, pattern: str) -> None:
    with pytest.raises(VerifyError, match=pattern):
        verify_run(run)
    assert not is_verified(run)


# --- the good case ----------------------------------------------------------------------------
def test_a_good_run_verifies_and_gets_verification_json(run):
    result = verify_run(run)
    assert result["run_hash"] and result["episodes"] == 2 and result["warnings"] == []
    assert is_verified(run)
    v = json.loads((run / "verification.json").read_text())
    assert v["date"] == json.loads((run / "run.json").read_text())["manifest"]["date"]


def test_any_later_change_unverifies_the_run(run):
    verify_run(run)
    (run / "run.json").write_text((run / "run.json").read_text() + " ")
    assert not is_verified(run)  # the run's hash is computed from the files as they are
    refused(run, "run.json does not match its sha256")


# --- secrets ----------------------------------------------------------------------------------
@pytest.mark.parametrize("where", ["header", "body", "url"])
def test_a_planted_key_is_refused(run, where):
    cassette, refs, data = blobs(run)
    it = data[0]
    if where == "header":
        it["request"]["headers"]["Authorization"] = ["Bearer sk-" + "A" * 40]
    elif where == "body":
        it["response"]["body"]["string"] = it["response"]["body"]["string"].replace(
            "Repairing", "sk-ant-" + "b" * 40 + " Repairing")
    else:
        it["request"]["uri"] += "?key=AIza" + "c" * 35
    rewrite(run, cassette, refs, 0, it)
    seal_run(run)  # a consistent but malicious submission: only the scan can catch it
    refused(run, "looks like (an API-key header|a bearer token|an OpenAI key|an Anthropic "
            "key|a Google API key|a key in a URL)")


def test_a_yaml_cassette_with_an_unsafe_tag_is_refused_without_running(run, tmp_path):
    marker = tmp_path / "pwned"
    (run / "easy" / "trial-1.yaml").write_text(
        f'interactions: !!python/object/apply:os.system ["touch {marker}"]\n')
    seal_run(run)
    refused(run, "YAML cassettes are refused")
    assert not marker.exists()


def test_a_yaml_cassette_disguised_as_json_gz_is_refused(run, tmp_path):
    marker = tmp_path / "pwned"
    (run / "easy" / "trial-0.json.gz").write_bytes(gzip.compress(
        f'!!python/object/apply:os.system ["touch {marker}"]\n'.encode()))
    seal_run(run)
    refused(run, "not valid JSON|not a hintbench cassette")
    assert not marker.exists()


# --- tampering --------------------------------------------------------------------------------
def _valid_second_response(data):  # type: ignore[no-untyped-def]
    return data[1]["response"]


def test_an_edited_response_is_a_hash_mismatch(run):
    cassette, refs, data = blobs(run)
    data[0]["response"] = _valid_second_response(data)
    rewrite(run, cassette, refs, 0, data[0])
    refused(run, "does not match its sha256|not listed in files.json")


def test_an_edited_and_resealed_response_changes_the_replayed_score(run):
    cassette, refs, data = blobs(run)
    data[0]["response"] = _valid_second_response(data)
    rewrite(run, cassette, refs, 0, data[0])
    seal_run(run)
    refused(run, r"episode easy trial 0 replays to success \(N=1.*but run.json records success "
            r"\(N=2")


def test_an_edited_hint_is_a_request_mismatch_at_that_turn_with_a_diff(run):
    cassette, refs, data = blobs(run)
    body = data[1]["request"]["body"]
    assert "hits obstacle" in body
    data[1]["request"]["body"] = body.replace("hits obstacle", "grazes obstacle")
    rewrite(run, cassette, refs, 1, data[1])
    seal_run(run)
    refused(run, "(?s)request mismatch: episode easy trial 0, turn 2.*grazes obstacle")


def _files(run: Path) -> dict:
    return json.loads((run / "files.json").read_text())


def _write_files(run: Path, doc: dict) -> None:
    (run / "files.json").write_text(json.dumps(doc))


def test_a_file_listed_twice_is_refused(run):
    doc = _files(run)
    doc["files"].append(doc["files"][0])
    _write_files(run, doc)
    refused(run, "listed twice")


def test_a_missing_file_is_refused(run):
    next(run.glob("images/*.png")).unlink()
    refused(run, "listed in files.json but missing")


def test_an_extra_unlisted_file_is_refused(run):
    (run / "easy" / "notes.json").write_text("{}")
    refused(run, "notes.json is not listed in files.json")


def test_an_oversized_response_body_is_refused(run):
    cassette, refs, data = blobs(run)
    data[0]["response"]["body"]["string"] = "x" * 2_100_000
    rewrite(run, cassette, refs, 0, data[0])
    seal_run(run)
    refused(run, "exceeds the limit")


@pytest.mark.parametrize("bad", ["../outside.json", "/etc/passwd", "easy/../../x.json"])
def test_a_path_escaping_the_run_is_refused(run, bad):
    doc = _files(run)
    doc["files"].append({"path": bad, "bytes": 1, "sha256": "0" * 64})
    _write_files(run, doc)
    refused(run, "not a plain path inside the run")


def test_a_symlink_is_refused(run, tmp_path):
    (tmp_path / "secret.json").write_text("{}")
    (run / "easy" / "link.json").symlink_to(tmp_path / "secret.json")
    refused(run, "symbolic link")


def test_run_files_lists_regular_files_in_pathlib_order(tmp_path):
    """files.json's order and membership: regular files only (no symlink to a file or a
    folder, no FIFO, no folder), the two bookkeeping files left out only at the top, sorted
    as pathlib sorts paths (by components: "a/b" before "a-b"), hidden files included."""
    import os

    from benchmark.sealing import run_files

    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "x.json").write_text("{}")
    run = tmp_path / "run"
    for rel in ("a/b", "a-b", "a/c/d", ".hidden", "files.json", "verification.json",
                "sub/files.json", "Z", "é"):
        (run / rel).parent.mkdir(parents=True, exist_ok=True)
        (run / rel).write_text("x")
    (run / "link.json").symlink_to(tmp_path / "outside" / "x.json")
    (run / "linked-folder").symlink_to(tmp_path / "outside")
    os.mkfifo(run / "fifo")
    (run / "empty").mkdir()
    expected = sorted(p.relative_to(run) for p in run.rglob("*")
                      if p.is_file() and not p.is_symlink()
                      and p.relative_to(run).as_posix() not in {"files.json",
                                                                "verification.json"})
    listed = run_files(run)
    assert listed == expected
    assert [p.as_posix() for p in listed] == [".hidden", "Z", "a/b", "a/c/d", "a-b",
                                              "sub/files.json", "é"]


@settings(max_examples=300)
@given(st.lists(st.tuples(st.text() | st.sampled_from(["\udc80", "a\ud800b", "x/\x7f"]),
                          st.integers(min_value=0, max_value=2**63),
                          st.text(alphabet="0123456789abcdef\"\\é\x00", max_size=64)),
                max_size=6))
def test_files_json_text_is_jsons_own(entries):
    """`listing_text` writes what json.dumps(indent=1, sort_keys=True) would, for any paths
    (quotes, backslashes, control characters, non-ASCII, lone surrogates) and sizes: every
    run's hash depends on these bytes."""
    from benchmark.sealing import listing_text

    doc = {"schema_version": 1,
           "files": [{"path": p, "bytes": n, "sha256": d} for p, n, d in entries]}
    assert listing_text(entries) == json.dumps(doc, indent=1, sort_keys=True) + "\n"


def test_an_unsealed_run_is_refused(run):
    (run / "files.json").unlink()
    refused(run, "not sealed")


def test_run_json_must_match_its_schema(run):
    doc = json.loads((run / "run.json").read_text())
    doc["config"]["protocol"] = "telepathy"
    (run / "run.json").write_text(json.dumps(doc))
    seal_run(run)
    refused(run, "run.json does not match its schema at config/protocol")


def test_cli_verify_exits_1_with_the_reason(run, capsys):
    from benchmark.cli import main

    (run / "easy" / "extra.json").write_text("{}")
    with pytest.raises(SystemExit) as exc:
        main(["verify", str(run)])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "extra.json is not listed" in err and err.count("\n") == 1


def test_a_problem_outside_the_suites_is_stored_and_revalidated(tmp_path):
    from benchmark.problems.io import dump_problem
    from benchmark.problems.suites import get_problem

    text = dump_problem(get_problem("easy")).replace('"id": "easy"', '"id": "my-easy"')
    src = tmp_path / "mine.json"
    src.write_text(text)
    config = RunConfig(model="openai:baseline-oracle", problems=(str(src),), trials=1)
    with BaselineServer() as server:
        record_run(config, run_id="mine", base_url=server.start(), cassettes=tmp_path / "c",
                   out=tmp_path / "o", policy=FAST)
    run = tmp_path / "c" / "mine"
    src.unlink()  # the submission must not depend on the submitter's files
    assert (run / "problems" / "my-easy.json").is_file()
    verify_run(run)
    stored = run / "problems" / "my-easy.json"
    doc = json.loads(stored.read_text())
    doc["obstacles"][0] = [[2, 0], [4, 0], [3, 0.5], [4, 1], [2, 1]]  # not convex
    stored.write_text(json.dumps(doc))
    seal_run(run)
    refused(run, "problems/my-easy.json: .*obstacle 1 is not convex")


def _report_model(run: Path, model: str) -> None:
    """Make every recorded response report `model` (as a provider that renames would)."""
    for cassette in sorted(run.glob("*/trial-*.json.gz")):
        _, refs, data = blobs(run, cassette.parent.name)
        for i, it in enumerate(data):
            body = json.loads(it["response"]["body"]["string"])
            body["model"] = model
            it["response"]["body"]["string"] = json.dumps(body)
            rewrite(run, cassette, refs, i, it)
            refs = json.loads(gzip.decompress(cassette.read_bytes()))["interactions"]


def test_verify_warns_when_the_reported_model_id_differs(run):
    _report_model(run, "claude-3-haiku-20240307")
    doc = json.loads((run / "run.json").read_text())
    doc["recording"]["models_reported"] = ["claude-3-haiku-20240307"]
    (run / "run.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    seal_run(run)
    result = verify_run(run)
    assert result["warnings"] and "claude-3-haiku-20240307" in result["warnings"][0]
    assert "'baseline-greedy'" in result["warnings"][0]


def test_a_false_models_reported_claim_is_refused(run):
    doc = json.loads((run / "run.json").read_text())
    doc["recording"]["models_reported"] = ["gpt-4o"]
    (run / "run.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    seal_run(run)
    refused(run, "models_reported .* is not what the responses report")


@pytest.mark.parametrize("edit,reason", [
    (lambda d: d["episodes"].append(d["episodes"][0]), "lists episode 'easy' trial 0 more than once"),
    (lambda d: d["config"].update(preset="collision"), "does not name its hints"),
    (lambda d: d["recording"].update(model_sent="gpt-4o"), "model_sent differs"),
    (lambda d: d["manifest"].update(packages={}), "does not record the version"),
    (lambda d: d["manifest"].update(problems_hash="0" * 64), "problems_hash"),
    (lambda d: d.update(recording="x"), "not a recorded hintbench run|malformed"),
    (lambda d: d["recording"].update(retry_policy="junk"), "malformed"),
])
def test_claims_in_run_json_must_follow_from_the_run(run, edit, reason):
    doc = json.loads((run / "run.json").read_text())
    edit(doc)
    (run / "run.json").write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")
    seal_run(run)
    refused(run, reason)


def test_a_replaced_image_is_refused(run):
    images = sorted(run.glob("images/*.png"))
    images[1].write_bytes(images[0].read_bytes())
    seal_run(run)
    refused(run, "its pixels do not match its name")


def test_an_unused_padding_file_is_refused(run):
    (run / "easy" / "trial-7.json.gz").write_bytes(gzip.compress(b" " * 1000))
    seal_run(run)
    refused(run, "not used by any episode")


def test_a_cassette_listing_more_exchanges_than_its_cap_is_refused(run):
    cassette, refs, _ = blobs(run)
    cassette.write_bytes(gzip.compress(json.dumps(
        {"format": "hintbench-cassette", "version": 1, "interactions": refs * 50}).encode()))
    seal_run(run)
    refused(run, "more than the episode's cap")


def test_a_corrupt_gzip_stream_is_a_one_line_refusal(run):
    cassette, _, _ = blobs(run)
    data = bytearray(cassette.read_bytes())
    data[12:20] = b"\x00" * 8
    cassette.write_bytes(bytes(data))
    seal_run(run)
    refused(run, "gzip|JSON|malformed")


def test_a_subfolder_without_run_json_is_not_skipped(tmp_path, capsys):
    from benchmark.cli import main

    (tmp_path / "sneaky").mkdir()
    with pytest.raises(SystemExit) as exc:
        main(["verify", str(tmp_path)])
    assert exc.value.code == 2 and "sneaky is not a recorded run" in capsys.readouterr().err


def test_replaying_a_run_whose_extra_is_missing_names_the_extra(run, monkeypatch):
    from benchmark.errors import BadInputError
    from benchmark.recording.replay import replay_run

    doc = json.loads((run / "run.json").read_text())
    doc["config"]["model"] = "anthropic:claude-3-5-sonnet-20240620"
    (run / "run.json").write_text(json.dumps(doc))
    import sys

    monkeypatch.setitem(sys.modules, "anthropic", None)  # as if the extra were not installed
    with pytest.raises(BadInputError, match=r"hintbench\[anthropic\]"):
        replay_run(run, out=None)


def test_recording_a_file_that_reuses_a_shipped_id_is_refused(tmp_path):
    from benchmark.errors import BadInputError
    from benchmark.problems.io import dump_problem
    from benchmark.problems.suites import get_problem

    text = dump_problem(get_problem("easy")).replace('"id": "easy"', '"id": "maze"')
    src = tmp_path / "maze.json"
    src.write_text(text)
    config = RunConfig(model="openai:baseline-straight", problems=(str(src),), trials=1)
    with BaselineServer() as server, pytest.raises(BadInputError, match="shipped problem's"):
        record_run(config, run_id="fake", base_url=server.start(), cassettes=tmp_path / "c",
                   out=tmp_path / "o", policy=FAST)
    assert not (tmp_path / "c" / "fake").exists() and not (tmp_path / "o").exists()


def test_a_recorded_file_problem_keeps_no_local_path(tmp_path):
    from benchmark.problems.io import dump_problem
    from benchmark.problems.suites import get_problem

    src = tmp_path / "private" / "mine.json"
    src.parent.mkdir()
    src.write_text(dump_problem(get_problem("easy")).replace('"id": "easy"', '"id": "my-easy"'))
    config = RunConfig(model="openai:baseline-oracle", problems=(str(src),), trials=1)
    with BaselineServer() as server:
        url = server.start()
        record_run(config, run_id="mine", base_url=url, cassettes=tmp_path / "c",
                   out=tmp_path / "o", policy=FAST)
        # Resuming with the same flags (the local path) is the same configuration.
        record_run(config, run_id="mine", base_url=url, cassettes=tmp_path / "c",
                   out=tmp_path / "o", policy=FAST, resume=True)
    text = (tmp_path / "c" / "mine" / "run.json").read_text()
    assert "private" not in text and '"problems/my-easy.json"' in text
