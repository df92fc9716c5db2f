"""`check --paths-file F --json --jobs N`: workers answer chunks, and the output is the same."""

from __future__ import annotations

import contextlib
import json
import multiprocessing as mp
import os
import threading
from concurrent.futures import Future
from fractions import Fraction
from random import Random

import pytest
from fake_pools import flaky_pool
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.checker import check_path
from benchmark.cli import check_batch, main
from benchmark.problems.suites import load_suite
from benchmark.recording import pools as recording


def run(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


@pytest.fixture
def paths_file(tmp_path):
    """400 lines over the handcrafted problems, with every kind of line a batch meets: good
    paths, blank lines, an unknown problem, a number beyond the limits, bad JSON, a string."""
    rng = Random(3)
    problems = load_suite("handcrafted")
    lines = []
    for i in range(400):
        p = problems[i % len(problems)]
        x0, x1, y0, y1 = (float(v) for v in p.workspace.bounds())
        pts = [[round(x0 + rng.random() * (x1 - x0), 2), round(y0 + rng.random() * (y1 - y0), 2)]
               for _ in range(rng.randint(1, 8))]
        lines.append(json.dumps({"problem": p.id, "path": pts}))
        if i % 37 == 5:
            lines.append("")
        if i % 53 == 7:
            lines.append('{"problem": "no-such-problem", "path": [[0, 0]]}')
        if i % 61 == 11:
            lines.append('{"problem": "easy", "path": [[1e9, 0]]}')
        if i % 71 == 13:
            lines.append('{"problem": "easy", "path": [[0, 0]')
        if i % 83 == 17:
            lines.append('"just a string"')
    f = tmp_path / "paths.jsonl"
    f.write_text("\n".join(lines) + "\n")
    return f


@pytest.fixture
def small_chunks(monkeypatch):
    monkeypatch.setattr(check_batch, "CHUNK_LINES", 7)  # many more chunks than processes
    monkeypatch.setattr(check_batch, "PARALLEL_MIN_BYTES", 0)  # the test file is small


_NOTED: dict = {}


def _noted_chunk(chunk):
    """`_worker_chunk`, noting which process answered (a fork of the test finds it patched)."""
    with _NOTED["file"].open("a") as fh:
        fh.write(f"{os.getpid()}\n")
    return _NOTED["real"](chunk)


def _by_one(capsys, paths_file) -> str:
    code, out, _ = run(capsys, "check", "--paths-file", str(paths_file), "--json")
    assert code == 0
    return out


def test_workers_give_the_same_lines_in_the_same_order(capsys, paths_file, small_chunks,
                                                        monkeypatch, tmp_path):
    """Three processes (this one and two forks) answer 58 chunks; the output is byte for byte
    the one-process output, every line answered once, and no worker is left afterwards."""
    alone = _by_one(capsys, paths_file)
    assert threading.active_count() == 1  # so the pool forks this process
    answered_by = tmp_path / "pids"
    monkeypatch.setitem(_NOTED, "file", answered_by)
    monkeypatch.setitem(_NOTED, "real", check_batch._worker_chunk)
    monkeypatch.setattr(check_batch, "_worker_chunk", _noted_chunk)
    code, out, err = run(capsys, "check", "--paths-file", str(paths_file), "--json",
                         "--jobs", "3")
    assert code == 0 and err == ""
    assert out == alone
    kinds = [json.loads(line).get("error", "verdict")[:20] for line in out.splitlines()]
    assert kinds.count("verdict") == 400 and len(kinds) > 420  # and every error line
    assert mp.active_children() == []
    workers = set(answered_by.read_text().split())
    assert workers and str(os.getpid()) not in workers  # the forks answered some chunks


def test_workers_of_a_fork_server_give_the_same_lines(capsys, paths_file, small_chunks,
                                                      monkeypatch):
    """Where this process runs another thread, forking it is unsafe: the pool is a fork
    server's, and the output is still the same."""
    alone = _by_one(capsys, paths_file)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    made = []
    real = recording.process_pool

    @contextlib.contextmanager
    def watched(*args, **kwargs):
        made.append(args[0])
        with real(*args, **kwargs) as pool:
            yield pool

    monkeypatch.setattr(recording, "process_pool", watched)
    try:
        code, out, _ = run(capsys, "check", "--paths-file", str(paths_file), "--json",
                           "--jobs", "2")
    finally:
        stop.set()
        other.join()
    assert code == 0 and made == [1] and out == alone
    assert mp.active_children() == []


def test_a_failing_worker_loses_no_line(capsys, paths_file, small_chunks, monkeypatch):
    """Every other chunk a worker returns fails, and the 9th submit finds the pool broken: those
    chunks are answered here, the output is unchanged, and the command says so."""
    alone = _by_one(capsys, paths_file)
    monkeypatch.setattr(recording, "forking_pool", flaky_pool(broken_at=9))
    code, out, err = run(capsys, "check", "--paths-file", str(paths_file), "--json",
                         "--jobs", "2")
    assert code == 0 and out == alone
    assert "a check worker failed (RuntimeError: a worker's chunk failed)" in err
    assert "the check workers stopped (BrokenProcessPool: the pool broke)" in err


def test_a_small_file_is_checked_here_alone(capsys, paths_file, monkeypatch):
    """Below PARALLEL_MIN_BYTES no pool is made: starting one would cost more than it saves."""

    def no_pool(*_args, **_kwargs):
        raise AssertionError("a pool was made for a small file")

    monkeypatch.setattr(recording, "forking_pool", no_pool)
    code, out, _ = run(capsys, "check", "--paths-file", str(paths_file), "--json", "--jobs", "2")
    assert code == 0 and out.count("\n") > 400


def test_jobs_with_stdin_is_refused_with_a_reason(capsys):
    code, _, err = run(capsys, "check", "--paths-file", "-", "--json", "--jobs", "2")
    assert code == 2 and "--jobs needs a file" in err and err.count("\n") == 1


_PROBLEMS = load_suite("handcrafted")


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_PROBLEMS), st.lists(st.tuples(st.integers(-50, 150), st.integers(-50, 150),
                                                      st.integers(0, 3)), min_size=1, max_size=8),
       st.booleans(), st.booleans(), st.sampled_from(["exact", "z3"]),
       st.text(max_size=12) | st.sampled_from(["easy", 'a "quoted" \\ id', "snow\u2603man.json"]))
def test_a_verdict_line_is_the_json_of_the_verdict(problem, raw, from_start, workspace_check,
                                                   engine, ref):
    """The directly written line equals json.dumps of the verdict's JSON for any path: hits and
    witnesses (terminating or not), prefixes, waypoints outside the workspace, no first
    collision, either workspace setting, and problem references that need escaping."""
    x0, x1, y0, y1 = problem.workspace.bounds()
    path = tuple((x0 + (x1 - x0) * Fraction(a, 100 * 3**d), y0 + (y1 - y0) * Fraction(b, 100))
                 for a, b, d in raw)
    if from_start:  # a start-set corner first, so that the prefix is not empty
        path = (problem.init.vertices[0], *path)
    verdict = check_path(problem, path, workspace_check=workspace_check)
    expected = json.dumps({"problem": ref, "engine": engine, **verdict.to_json()},
                          sort_keys=True)
    assert check_batch.verdict_line(ref, engine, verdict) == expected


def test_a_slow_worker_does_not_make_this_process_hoard_answers(capsys, paths_file,
                                                                small_chunks, monkeypatch):
    """While the oldest chunk is with a worker, this process answers at most READY_AHEAD
    chunks ahead of it and then waits: a stalled worker cannot make it hold the whole file's
    answers. The output is unchanged."""
    alone = _by_one(capsys, paths_file)
    monkeypatch.setattr(check_batch, "READY_AHEAD", 4)
    held = threading.Event()
    in_worker = threading.local()
    answered_while_held: list[int] = []
    real_answer = check_batch.answer_chunk

    def counting(*args):  # type: ignore[no-untyped-def]
        if held.is_set() and not getattr(in_worker, "on", False):
            answered_while_held.append(1)  # answered by this process, not the "worker"
        return real_answer(*args)

    monkeypatch.setattr(check_batch, "answer_chunk", counting)

    class SlowFirstPool:
        def __init__(self) -> None:
            self.n = 0

        def submit(self, fn, *args):
            self.n += 1
            future: Future = Future()
            in_worker.on = True
            result = fn(*args)
            in_worker.on = False
            if self.n == 1:  # the oldest chunk in flight: held for a while
                held.set()

                def release() -> None:
                    held.wait()
                    threading.Event().wait(0.5)
                    held.clear()
                    future.set_result(result)

                threading.Thread(target=release, daemon=True).start()
            else:
                future.set_result(result)
            return future

    @contextlib.contextmanager
    def slow(jobs, modules, setup=None, setup_args=()):
        setup(*setup_args)
        yield SlowFirstPool()

    monkeypatch.setattr(recording, "forking_pool", slow)
    code, out, _ = run(capsys, "check", "--paths-file", str(paths_file), "--json", "--jobs", "2")
    assert code == 0 and out == alone
    assert 0 < len(answered_while_held) <= 4
