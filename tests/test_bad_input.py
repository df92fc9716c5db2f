"""Bad input always gets one clear error line and a non-zero exit, never a traceback."""

from __future__ import annotations

import json
from fractions import Fraction

import pytest

from benchmark.checker import check_path
from benchmark.cli import main
from benchmark.errors import BadInputError
from benchmark.geometry.numbers import NumberError, to_fraction
from benchmark.problems.io import dump_problem
from benchmark.problems.suites import get_problem


def run(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_a_deeply_nested_path_is_one_error_line(capsys):
    code, _, err = run(capsys, "check", "easy", "--path", "[" * 5000 + "]" * 5000)
    assert code == 2 and "nested too deeply" in err and err.count("\n") == 1


def test_a_batch_line_that_is_not_utf8_is_reported_and_the_batch_goes_on(tmp_path, capsys):
    f = tmp_path / "paths.jsonl"
    f.write_bytes(b'{"problem": "easy", "path": [[0.5, 0.5]]}\n\xff\xfe\n'
                  b'{"problem": "easy", "path": [[0.5, 0.5]]}\n')
    code, out, _ = run(capsys, "check", "--paths-file", str(f), "--json")
    lines = [json.loads(x) for x in out.splitlines()]
    assert code == 0 and len(lines) == 3
    assert "valid" in lines[0] and "UTF-8" in lines[1]["error"] and "valid" in lines[2]


def test_binary_floats_never_reach_an_engine():
    for engine in ("exact", "z3"):
        with pytest.raises(BadInputError, match="exact numbers"):
            check_path(get_problem("easy"), [(0.1, 0.1), (4.5, 4.5)], engine=engine)
    assert check_path(get_problem("easy"), [(Fraction(1, 2), 1)]).starts_in_init


def test_integer_literals_are_bounded_like_decimals():
    assert to_fraction(10**30 - 1) == 10**30 - 1  # 30 digits
    with pytest.raises(NumberError, match="more than 30 integer digits"):
        to_fraction(10**30)


def test_a_problem_file_reusing_a_suite_id_with_other_geometry_is_refused(tmp_path, capsys):
    extra = '"obstacles": [\n[[9, 9], [10, 9], [10, 10]],'
    text = dump_problem(get_problem("easy")).replace('"obstacles": [', extra, 1)
    f = tmp_path / "easy.json"
    f.write_text(text)
    code, _, err = run(capsys, "run", "--model", "baseline:oracle", "--suite", "handcrafted",
                       "--problem", str(f), "--out", str(tmp_path / "r"), "--quiet")
    assert code == 2 and "already taken" in err


def test_an_unusable_oracle_length_in_a_user_file_gives_no_ratio(tmp_path, capsys):
    doc = json.loads(dump_problem(get_problem("easy")))
    doc["id"], doc["suite"] = "my-easy", "custom"
    doc["difficulty"] = {"oracle_length": "n/a"}
    f = tmp_path / "mine.json"
    f.write_text(json.dumps(doc))
    code, _, err = run(capsys, "run", "--model", "baseline:oracle", "--problem", str(f),
                       "--out", str(tmp_path / "r"), "--quiet")
    assert code == 0, err
    summary = json.loads((tmp_path / "r" / "run.json").read_text())["episodes"][0]
    assert summary["outcome"] == "success" and summary["length_ratio"] is None


# --- a new user's first hour: settings are checked before anything is sent or written --------

SAMPLING = [
    (("--temperature", "nan"), "--temperature nan: give a finite number >= 0"),
    (("--temperature", "inf"), "--temperature inf: give a finite number >= 0"),
    (("--temperature", "-3"), "--temperature -3.0: give a finite number >= 0"),
    (("--max-tokens", "0"), "--max-tokens 0: give a whole number from 1 to 1,000,000"),
    (("--max-tokens", "-5"), "--max-tokens -5: give a whole number from 1 to 1,000,000"),
]


@pytest.mark.parametrize(("flags", "message"), SAMPLING)
@pytest.mark.parametrize("command", ["run", "record"])
def test_sampling_settings_are_refused_before_anything_is_written(command, flags, message,
                                                                   tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = [command, "--problem", "easy", *flags]
    if command == "record":
        args += ["--model", "openai:m", "--base-url", "http://127.0.0.1:9/v1", "--run-id", "x"]
    code, _, err = run(capsys, *args)
    assert code == 2 and err.startswith(f"error: {message}") and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []  # no cassettes/, no runs/: nothing blocks a retry


@pytest.mark.parametrize(("model", "temperature", "message"), [
    ("anthropic:claude-x", "1.5", "the anthropic API takes 0 to 1"),
    ("gemini:gemini-x", "2.5", "the gemini API takes 0 to 2"),
    ("openai:gpt-x", "2.5", "the openai API takes 0 to 2"),
])
def test_a_providers_own_temperature_range_applies_to_its_api(model, temperature, message,
                                                              tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "record", "--model", model, "--temperature", temperature,
                       "--problem", "easy", "--run-id", "x", "--dry-run")
    assert code == 2 and message in err and list(tmp_path.iterdir()) == []


def test_an_openai_compatible_server_elsewhere_takes_any_finite_temperature():
    from benchmark.runs.config import RunConfig

    config = RunConfig(model="openai:local", temperature=3.0, base_url="http://127.0.0.1:1/v1")
    assert config.temperature == 3.0


@pytest.mark.parametrize(("url", "message"), [
    ("not-a-url", "--base-url 'not-a-url' is not a URL"),
    ("ftp://example.com/v1", "is not a URL"),
    ("http://", "is not a URL"),
    ("http://127.0.0.1:99999/v1", "is not a URL"),
    ("http://user:pw@127.0.0.1:8765/v1", "put no credentials in the URL"),
    ("http://127.0.0.1:8765/v1?key=abc", "has no query or fragment"),
])
def test_a_bad_base_url_is_named(url, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, "record", "--model", "openai:m", "--base-url", url,
                       "--problem", "easy", "--run-id", "x")
    assert code == 2 and message in err and "OPENAI_API_KEY" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_nan_in_a_stored_config_is_refused():
    from benchmark.runs.config import RunConfig

    with pytest.raises(BadInputError, match="finite number"):
        RunConfig.from_json({**RunConfig().to_json(), "temperature": float("nan")})


def test_quoted_numbers_in_a_path_are_refused(capsys):
    code, _, err = run(capsys, "check", "easy", "--path", '[[0.5, "0.5"], [4.5, 4.5]]')
    assert code == 2 and "'0.5' is a string; write numbers without quotes" in err


@pytest.mark.parametrize("literal", ["1" * 5000, "0." + "1" * 5000, "1" * 5000 + ".5"])
def test_a_huge_number_is_cut_in_the_message_with_its_length(literal, capsys):
    code, _, err = run(capsys, "check", "easy", "--path", f"[[{literal}, 1]]")
    assert code == 2 and err.count("\n") == 1 and len(err) < 400
    assert f"({len(literal)} characters)" in err
    assert "sys.set_int_max_str_digits" not in err


def test_a_missing_paths_file_is_named_before_asking_for_json(capsys):
    code, _, err = run(capsys, "check", "--paths-file", "no-such-file.jsonl")
    assert code == 2 and "cannot read --paths-file no-such-file.jsonl" in err


def test_verify_and_replay_name_a_local_run_directory(tmp_path, capsys):
    code, _, _ = run(capsys, "run", "--model", "baseline:oracle", "--problem", "easy",
                     "--out", str(tmp_path / "r"), "--quiet")
    assert code == 0
    for command in ("verify", "replay"):
        code, _, err = run(capsys, command, str(tmp_path / "r"))
        assert code == 2 and "is a run directory written by `hintbench run`" in err
        assert "--resume" not in err


def test_solve_prints_a_path_that_check_accepts(capsys):
    code, out, _ = run(capsys, "solve", "maze", "--path-only")
    assert code == 0 and out.startswith("[[")
    code, out, _ = run(capsys, "check", "maze", "--path", out.strip())
    assert code == 0 and "maze: VALID" in out
    code, out, _ = run(capsys, "solve", "maze")
    assert "hintbench check maze --path" in out and "new_path = " not in out


def test_problems_list_never_cuts_ids_and_is_tab_separated_when_piped(capsys):
    code, out, _ = run(capsys, "problems", "list")
    lines = out.splitlines()
    assert code == 0 and lines[0].split("\t")[:2] == ["id", "suite"]
    ids = [line.split("\t")[0] for line in lines[1:]]
    assert "box-boundary" in ids and "diagonal-wall" in ids and "rand-k5-19" in ids
    assert all("…" not in line for line in lines)
    assert {line.split("\t")[1] for line in lines[1:]} == {"handcrafted", "random", "paper-random",
                                                           "handcrafted-r", "random-r"}


def test_an_all_error_recording_exits_1_stays_incomplete_and_can_be_retried(tmp_path,
                                                                             monkeypatch, capsys):
    from benchmark.providers.baseline_server import BaselineServer

    monkeypatch.chdir(tmp_path)
    with BaselineServer() as server:
        url = server.start()
        args = ["record", "--model", "openai:no-such-model", "--base-url", url, "--problem",
                "easy", "--trials", "2", "--run-id", "x", "--quiet"]
        code, _, err = run(capsys, *args)
        assert code == 1 and "every episode ended in a provider error" in err
        assert "HTTP 404" in err and "--resume" in err and err.count("\n") == 1
        doc = json.loads((tmp_path / "cassettes" / "x" / "run.json").read_text())
        assert doc["status"] == "incomplete" and doc["results"] is None
        assert not (tmp_path / "cassettes" / "x" / "files.json").exists()  # never sealed
        code, _, err = run(capsys, *args)  # without --resume: the folder is named
        assert code == 2 and "--resume" in err
        code, _, err = run(capsys, *args, "--resume")  # retried: every episode again
        assert code == 1 and server.stats()["chat_requests"] == 4
    code, out, _ = run(capsys, "verify", "cassettes")  # a folder of runs: reported and skipped
    assert code == 0 and "skipped cassettes/x: an unfinished recording (2 of 2 episodes" in out
    code, _, err = run(capsys, "verify", "cassettes/x")  # named on its own: refused
    assert code == 1 and "unfinished recording" in err
    code, out, err = run(capsys, "site", "build", "--runs", "cassettes", "--out", "_site")
    assert code == 0 and "skipping cassettes/x: the run is not complete" in err


def test_an_all_error_local_run_exits_1_and_resume_tries_again(tmp_path, capsys):
    from benchmark.providers.baseline_server import BaselineServer

    with BaselineServer() as server:
        args = ["run", "--model", "openai:no-such-model", "--base-url", server.start(),
                "--problem", "easy", "--trials", "1", "--out", str(tmp_path / "r"), "--quiet"]
        code, _, err = run(capsys, *args)
        assert code == 1 and "every episode ended in a provider error" in err
        assert json.loads((tmp_path / "r" / "run.json").read_text())["status"] == "incomplete"
        code, _, err = run(capsys, *args, "--resume")
        assert code == 1 and server.stats()["chat_requests"] == 2
