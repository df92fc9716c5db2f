"""`hintbench check-submission`: a pull request that adds runs, verified by the base's code."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("check-submission")
@click.option("--base", "base", required=True, metavar="REF",
              help="The branch or commit the submission is made against, e.g. origin/main.")
@click.option("--head", "head", default="HEAD", show_default=True, metavar="REF",
              help="The submission's commit; its files are read from git as data, never run.")
@click.option("--repo", "repo", default=".", show_default=True,
              type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="A folder inside the git checkout.")
@click.option("--jobs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Worker processes for the replay of each new run.")
def check_submission(base: str, head: str, repo: Path, jobs: int) -> None:
    """Check a pull request as a submission: it may only add new cassettes/<run-id>/ folders,
    and each new run must pass `verify` under the installed hintbench.

    Lists what the commits since --base change and refuses, one line per path, anything else:
    code, tests, constraints, workflows, docs, or a published run changed, renamed or deleted.
    Then exports each new run from git's objects and verifies it. Exits 0 only when both hold
    (or when nothing under cassettes/ changes: a code change, which the test job tests).

    \b
    Example:
      hintbench check-submission --base main      # from the submission's branch; -> verified
    """
    from benchmark.recording.pools import worker_pool
    from benchmark.submission import check_submission as check

    with worker_pool(jobs):  # started by the first episode: a code change replays nothing
        check(repo, base, head, jobs=jobs, report=click.echo)
