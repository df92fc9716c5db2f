"""`hintbench site build|serve`: the static leaderboard site."""

from __future__ import annotations

from pathlib import Path

import click


@click.group()
def site() -> None:
    """Build or preview the static leaderboard site."""


@site.command("build")
@click.option("--runs", "runs", multiple=True, type=click.Path(path_type=Path),
              help="A recorded run, a run directory, or a folder of them (repeatable) "
              "[default: every run under cassettes/].")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Output folder, e.g. _site (a previous build there is replaced; any "
              "other non-empty folder is refused).")
@click.option("--jobs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Parallelism: N worker processes verify the runs the cache holds no pass "
              "for, and this process with N-1 workers renders the episode pages.")
@click.option("--quiet", is_flag=True, help="Only print the path of index.html.")
@click.option("--repository", "repository", default=None, metavar="URL",
              help="Where runs are submitted, for the submit page [default: pyproject.toml's "
              "Repository URL, else the checkout's git remote origin].")
@click.option("--allow-failed", is_flag=True,
              help="Exit 0 even when a recorded run fails verification (it is still shown as "
              "failed and never ranked).")
def build(runs: tuple[Path, ...], out: Path, jobs: int, quiet: bool, repository: str | None,
          allow_failed: bool) -> None:
    """Build the static site: leaderboard, paper view, run, problem, episode and comparison
    pages, plus leaderboard.json and leaderboard.csv.

    Every recorded run's status is earned in this build: the verification cache (outside any
    run, written only by `hintbench verify`) holds a pass of exactly its files under exactly
    this hintbench, or the build verifies it now. The output has no server side and no
    external resource; open index.html from disk or serve the folder from any static host.

    \b
    Example:
      hintbench site build --out _site      # -> _site/index.html
      hintbench site build --runs cassettes --runs runs/oracle-all --out _site2
    """
    from benchmark.errors import BadInputError, CheckFailedError
    from benchmark.site.build import build_site
    from benchmark.site.collect import DEFAULT_RUNS, DEFAULT_TRANSCRIBED, collect_runs
    from benchmark.site.repository import repository_url
    from benchmark.text import clip

    def log(message: str) -> None:
        if not quiet:
            click.echo(message, err=True)

    if not runs and not DEFAULT_RUNS.is_dir() and not DEFAULT_TRANSCRIBED.is_dir():
        raise BadInputError("there is no cassettes/ folder here, so there is nothing to build "
                            "from: run this in a hintbench checkout, or name the runs with "
                            "--runs DIR")
    where = repository_url(repository)  # a malformed --repository is refused before any work
    sources = collect_runs(list(runs) or None, jobs=jobs, log=log)
    if not sources:
        log("warning: no complete run found" + ("" if runs else " under cassettes/")
            + "; the site shows the paper's reported numbers only")
    report = build_site(sources, out, jobs=jobs, log=log, repository=where)
    if not quiet:
        click.echo(f"{report.runs} runs, {report.episodes} episode pages, {report.problems} "
                   f"problems, {report.comparisons} comparisons", err=True)
    click.echo(report.index.as_posix())
    failed = [s for s in sources if s.status == "failed"]
    if failed and not allow_failed:
        raise CheckFailedError(
            f"{len(failed)} recorded run(s) failed verification, e.g. {failed[0].path.name}: "
            f"{clip(failed[0].failure, 300)}; the site shows them as failed (pass "
            "--allow-failed to exit 0 anyway)")


@site.command("serve")
@click.argument("directory", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.option("--port", type=click.IntRange(0, 65535), default=8000, show_default=True)
def serve(directory: Path, port: int) -> None:
    """Preview a built site on http://127.0.0.1:PORT/ (loopback only; Ctrl-C stops it).

    \b
    Example:
      hintbench site serve _site --port 8000 &
    """
    from benchmark.site.serve import serve_site

    serve_site(directory, port=port, announce=lambda url: click.echo(f"serving {directory} on "
                                                                      f"{url}", err=True))
