"""`hintbench check-submission`: a pull request may add new runs and nothing else, and each new
run is verified by the installed hintbench, never by code the pull request brings.

Each test builds a throwaway git repository: a base commit with a published run and a few
files standing for the code, then a submission commit on top. The runs are recorded once per
module through the real SDK against serve-baseline.
"""

from __future__ import annotations

import gzip
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from benchmark.cli import main
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.runs.config import RunConfig
from benchmark.submission import SubmissionRefused, check_submission, judge

FAST = RetryPolicy(max_retries=3, backoff_base_s=0.01, backoff_max_s=0.02,
                   retry_after_cap_s=0.02, timeout_s=5.0)
ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(shutil.which("git") is None, reason="needs git")


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> Path:
    """Two small recorded runs: `published` (in the base) and `new-run` (the submission)."""
    tmp = tmp_path_factory.mktemp("submission-runs")
    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "rand-k1-00"),
                       trials=1, max_feedback=2)
    with BaselineServer() as server:
        url = server.start()
        for run_id in ("published", "new-run"):
            record_run(config, run_id=run_id, base_url=url, cassettes=tmp / "cassettes",
                       out=tmp / "runs" / run_id, policy=FAST)
    return tmp / "cassettes"


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(repo), *args], check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.fixture
def repo(runs, tmp_path) -> Path:
    """A repository whose base commit holds code, a test and one published run."""
    repo = tmp_path / "repo"
    (repo / "benchmark").mkdir(parents=True)
    (repo / "benchmark" / "verify.py").write_text("def verify_run():\n    ...\n")
    (repo / "tests").mkdir()
    (repo / "tests" / "test_x.py").write_text("def test_x():\n    assert True\n")
    (repo / "constraints.txt").write_text("vcrpy==9.4.2\n")
    shutil.copytree(runs / "published", repo / "cassettes" / "published")
    git(repo, "init", "-q", "-b", "main")
    git(repo, "config", "user.email", "t@example.invalid")
    git(repo, "config", "user.name", "t")
    git(repo, "add", "-A")
    git(repo, "commit", "-q", "-m", "base")
    git(repo, "checkout", "-q", "-b", "submission")
    return repo


def commit(repo: Path, message: str = "submission") -> None:
    git(repo, "add", "-A")
    git(repo, "commit", "-q", "-m", message)


def add_new_run(repo: Path, runs: Path, name: str = "new-run") -> Path:
    target = repo / "cassettes" / name
    shutil.copytree(runs / "new-run", target)
    return target


def run_cli(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


# --- named cases -----------------------------------------------------------------------------

def test_a_submission_that_adds_a_run_passes(repo, runs, capsys):
    add_new_run(repo, runs)
    commit(repo)
    code, out, err = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 0, err
    assert "new run: cassettes/new-run/" in out
    assert "verified cassettes/new-run (2 episodes, run hash" in out


def test_a_submission_that_also_edits_the_code_is_refused_naming_the_file(repo, runs, capsys):
    add_new_run(repo, runs)
    (repo / "benchmark" / "verify.py").write_text("def verify_run():\n    return True\n")
    commit(repo)
    code, out, err = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 1
    assert "refused: benchmark/verify.py: modified: a submission adds new cassettes/<run-id>/ " \
        "folders only" in out
    assert "cassettes/new-run" not in "\n".join(line for line in out.splitlines()
                                                  if line.startswith("refused"))
    assert err.startswith("error: the submission is refused: 1 path(s)")
    assert "verified" not in out  # nothing is verified when the diff is refused


@pytest.mark.parametrize("path", ["tests/test_x.py", "constraints.txt",
                                  ".github/workflows/ci.yml", "docs/new.md"])
def test_tests_constraints_workflows_and_docs_are_refused_too(repo, runs, path):
    add_new_run(repo, runs)
    target = repo / path
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text("changed\n")
    commit(repo)
    refused = dict(judge(repo, "main").refused)
    assert list(refused) == [path]


def test_a_submission_that_edits_a_published_run_is_refused(repo, runs, capsys):
    add_new_run(repo, runs)
    run_json = repo / "cassettes" / "published" / "run.json"
    run_json.write_text(run_json.read_text().replace('"complete"', '"complete" '))
    commit(repo)
    code, out, _ = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 1
    assert "refused: cassettes/published/run.json: modified in the published run " \
        "cassettes/published/: a published run never changes" in out


def test_a_submission_that_deletes_a_published_run_file_is_refused(repo, runs):
    (repo / "cassettes" / "published" / "files.json").unlink()
    commit(repo)
    assert judge(repo, "main").refused == [
        ("cassettes/published/files.json", "deleted in the published run cassettes/published/: "
         "a published run never changes; record a new run under a new run id")]


def test_a_submission_that_renames_a_run_is_refused(repo, capsys):
    git(repo, "mv", "cassettes/published", "cassettes/renamed")
    commit(repo)
    code, out, _ = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 1
    refused = [line for line in out.splitlines() if line.startswith("refused:")]
    assert refused and all("cassettes/published/" in line for line in refused)
    assert all("deleted in the published run" in line for line in refused)


def test_a_new_run_that_fails_verify_is_refused_with_verifys_reason(repo, runs, capsys):
    folder = add_new_run(repo, runs)
    blob = sorted((folder / "interactions").glob("*.json.gz"))[0]
    data = json.loads(gzip.decompress(blob.read_bytes()))
    data["response"]["body"]["string"] = data["response"]["body"]["string"].replace("1", "2", 1)
    blob.write_bytes(gzip.compress(json.dumps(data).encode()))
    commit(repo)
    code, out, err = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 1
    assert "new run: cassettes/new-run/" in out
    assert err.startswith("error: cassettes/new-run: ") and "does not match its sha256" in err


def test_the_run_is_read_from_the_commit_not_the_working_tree(repo, runs):
    """An uncommitted edit of the new run changes nothing: git's objects are what is checked."""
    folder = add_new_run(repo, runs)
    commit(repo)
    (folder / "run.json").write_text("{}")  # not committed
    result = check_submission(repo, "main", report=lambda _line: None)
    assert result == {"kind": "submission", "runs": [
        {"run_id": "new-run", "episodes": 2, "run_hash": result["runs"][0]["run_hash"]}]}


def test_a_symbolic_link_in_a_new_run_is_refused(repo, runs):
    folder = add_new_run(repo, runs)
    (folder / "link.json").symlink_to("run.json")
    commit(repo)
    with pytest.raises(SubmissionRefused, match="link.json is a symbolic link"):
        check_submission(repo, "main", report=lambda _line: None)


def test_a_code_change_is_not_a_submission(repo, capsys):
    (repo / "benchmark" / "verify.py").write_text("# a code change\n")
    commit(repo)
    code, out, _ = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(repo))
    assert code == 0
    assert out.startswith("code change: ")


def test_commits_that_add_no_run_under_cassettes_are_refused(repo):
    (repo / "cassettes" / "notes.txt").write_text("hello\n")
    commit(repo)
    assert [p for p, _ in judge(repo, "main").refused] == ["cassettes/notes.txt"]


@pytest.mark.parametrize(("args", "message"), [
    (("--base", "no-such-branch"), "--base 'no-such-branch' is not a commit of"),
    (("--base", "main", "--head", "--output"), "give a branch, tag or commit id"),
])
def test_bad_refs_get_one_error_line(repo, capsys, args, message):
    code, _, err = run_cli(capsys, "check-submission", *args, "--repo", str(repo))
    assert code == 2 and message in err and err.count("\n") == 1


def test_outside_a_git_checkout_it_says_so(tmp_path, capsys):
    code, _, err = run_cli(capsys, "check-submission", "--base", "main", "--repo", str(tmp_path))
    assert code == 2 and "is not inside a git checkout" in err


# --- the workflow runs it on the base's code ----------------------------------------------------

def test_the_submission_workflow_runs_the_base_code_and_nothing_from_the_pull_request():
    import yaml

    workflow = yaml.safe_load((ROOT / ".github" / "workflows" / "submission.yml").read_text())
    triggers = workflow.get("on", workflow.get(True))  # YAML 1.1 reads `on` as True
    # pull_request_target: the workflow file is the base branch's, so a pull request cannot
    # edit the check that judges it.
    assert list(triggers) == ["pull_request_target"]
    assert workflow["permissions"] == {"contents": "read"}
    [job] = workflow["jobs"].values()
    assert job.get("permissions", {"contents": "read"}) == {"contents": "read"}
    steps = job["steps"]
    checkouts = [s for s in steps if str(s.get("uses", "")).startswith("actions/checkout")]
    assert len(checkouts) == 1
    assert checkouts[0]["with"]["ref"] == "${{ github.event.pull_request.base.sha }}"
    assert checkouts[0]["with"]["persist-credentials"] is False
    text = json.dumps(steps)
    assert "secrets." not in text
    runs_ = [s["run"] for s in steps if "run" in s]
    head_refs = [r for r in runs_ if "head" in r.lower()]
    # The head commit is only fetched as objects and named to check-submission as data.
    for script in head_refs:
        for line in (x.strip() for x in script.splitlines() if "head" in x.lower()):
            assert line.startswith(("git fetch", "hintbench check-submission", "HEAD_SHA=",
                                    "#")), line
    assert any("hintbench check-submission" in r and "--base" in r for r in runs_)
    # Nothing from the pull request's tree is installed, sourced or run: the install is the
    # base checkout's, done before anything of the head is fetched.
    install = next(i for i, r in enumerate(runs_) if "pip install" in r)
    fetch = next(i for i, r in enumerate(runs_) if "git fetch" in r)
    assert install < fetch
    assert not any("checkout" in r and "git" in r for r in runs_)
