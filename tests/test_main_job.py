"""The main job publishes exactly the committed runs: tools/committed_runs.py and tools/main.sh.

A local recording (one made by following the README, say) must never reach the site by
accident, and an unfinished recording committed part by part is skipped, as `verify cassettes`
skips it. Each skipped run gets one line saying why.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOL = ROOT / "tools" / "committed_runs.py"

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True)


def _run(folder: Path, status: str = "complete") -> None:
    from benchmark.runs.config import RunConfig

    folder.mkdir(parents=True)
    config = RunConfig(model="openai:m", problems=("easy",)).to_json()
    (folder / "run.json").write_text(json.dumps({"kind": "hintbench-run", "status": status,
                                                 "episodes": [], "config": config,
                                                 "recording": {"problem_files": {}}}))


def test_only_committed_finished_runs_are_listed_and_the_others_are_named(tmp_path):
    repo = tmp_path / "repo"
    _run(repo / "cassettes" / "published")
    _run(repo / "cassettes" / "part-by-part", status="incomplete")
    _run(repo / "transcribed" / "paper-run")
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "-c", "user.email=t@example.invalid", "-c", "user.name=t", "commit", "-qm", "x")
    _run(repo / "cassettes" / "greedy-random")  # made by following the README: not committed
    done = subprocess.run([sys.executable, str(TOOL), "cassettes", "transcribed"], cwd=repo,
                          capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["cassettes/published", "transcribed/paper-run"]
    skipped = done.stderr.splitlines()
    assert skipped[0].startswith("skipped cassettes/greedy-random: not committed to git")
    assert any(line.startswith("skipped cassettes/part-by-part: an unfinished recording")
               for line in skipped)
    assert len(skipped) == 2


def test_outside_a_git_checkout_every_finished_run_is_listed(tmp_path):
    _run(tmp_path / "cassettes" / "a")
    _run(tmp_path / "cassettes" / "b")
    done = subprocess.run([sys.executable, str(TOOL), "cassettes"], cwd=tmp_path,
                          capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["cassettes/a", "cassettes/b"]


def test_the_main_job_verifies_and_publishes_the_committed_runs_only():
    script = (ROOT / "tools" / "main.sh").read_text()
    assert "python tools/committed_runs.py cassettes" in script
    assert 'hintbench verify "${recorded[@]}"' in script
    assert 'hintbench site build "${site_runs[@]}"' in script
    assert "hintbench verify cassettes" not in script
    # ... and ends by saying how to call hintbench when it made the environment itself.
    assert ". .venv/bin/activate" in script and ".venv/bin/hintbench" in script
