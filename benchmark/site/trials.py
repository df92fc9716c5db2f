"""A problem's trials on a run page: k/n, and an interval over them only where it means
something (issue 30 item 9).

Trials of one problem are replicates, not draws of problems: a deterministic model repeats
itself, so ten trials are ten copies and a Wilson interval over them (greedy's Box 10/10 gave
72.2-100) claims a precision the run does not have. So:

* a run is **deterministic** when it is a reference baseline (the baselines are deterministic
  programs) or its config sets temperature 0 (greedy decoding). Its rows show k/n only;
* in any other run (temperature above 0, or unset: the provider's default samples), a
  problem with 2 or more non-error trials also gets the Wilson interval over them, labelled
  "conditional on this problem": how often this model solves this one problem, not how it
  does on problems like it (that is the suite's interval over problems);
* an obstacle-count row pools different problems, so it never gets an interval over its
  episodes; the obstacle chart plots the mean over the count's problems of each problem's
  rate, and draws a Wilson whisker only when every problem has exactly one non-error trial
  (then it is an interval over problems).
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from benchmark.runs.metrics import wilson_interval
from benchmark.site.formatting import fixed, interval
from benchmark.site.runinfo import SiteRun

__all__ = ["CONDITIONAL", "determinism", "obstacle_points", "trial_cells", "trials_note"]

CONDITIONAL = "conditional on this problem"
ObstaclePoint = tuple[int, Fraction, str, Sequence[float] | None]


def determinism(run: SiteRun) -> str | None:
    """Why the run's trials of one problem are copies, or None where they can differ."""
    if run.is_reference:
        return "a reference baseline, a deterministic program"
    t = run.config.get("temperature")
    if isinstance(t, int | float) and not isinstance(t, bool) and t == 0:
        return "temperature 0 (greedy decoding)"
    return None


def trials_note(run: SiteRun) -> str:
    """The sentence above the run page's per-problem table."""
    why = determinism(run)
    if why is not None:
        return (f"deterministic ({why}): a problem's trials are copies of one another, so "
                "each row gives k/n and no interval over them.")
    t = run.config.get("temperature")
    return (f"trials can differ (temperature {'unset' if t is None else t}): beside a "
            f"problem's k/n, the 95% Wilson interval over its trials is {CONDITIONAL}, how "
            "often this model solves this one problem, not how it does on problems like it "
            "(that is the suite's interval over problems, above).")


def _counts(episodes: Sequence[dict[str, Any]]) -> dict[str, list[bool]]:
    by_problem: dict[str, list[bool]] = {}
    for e in episodes:
        if e.get("outcome") in ("success", "failure"):
            by_problem.setdefault(str(e.get("problem")), []).append(e["outcome"] == "success")
    return by_problem


def trial_cells(run: SiteRun, key: str, episodes: Sequence[dict[str, Any]]) -> dict[str, str]:
    """{"kn", "interval", "note"} of one per-problem row; `key` has a ":" for an
    obstacle-count row (several problems)."""
    by_problem = _counts(episodes)
    wins = [w for ws in by_problem.values() for w in ws]
    k, n = sum(wins), len(wins)
    if ":" in key:
        if all(len(ws) == 1 for ws in by_problem.values()):
            kn = f"{k}/{len(by_problem)} problems"
        else:
            kn = f"{k}/{n} episodes, {len(by_problem)} problems"
        return {"kn": kn, "interval": "-", "note": ""}
    if n < 2 or determinism(run) is not None:
        return {"kn": f"{k}/{n}", "interval": "-", "note": ""}
    return {"kn": f"{k}/{n}", "interval": interval(wilson_interval(k, n)), "note": CONDITIONAL}


def obstacle_points(run: SiteRun) -> list[ObstaclePoint]:
    """(obstacles, mean of the problems' rates, tooltip, Wilson over problems or None) per
    obstacle count, from the random suites (all episodes when the run has none)."""
    pool = [e for e in run.episodes if e.get("suite") in ("random", "paper-random")]
    if not pool:
        pool = list(run.episodes)
    by_k: dict[int, list[dict[str, Any]]] = {}
    for e in pool:
        k = e.get("n_obstacles")
        if isinstance(k, int) and not isinstance(k, bool):
            by_k.setdefault(k, []).append(e)
    out: list[ObstaclePoint] = []
    for k in sorted(by_k):
        by_problem = _counts(by_k[k])
        if not by_problem:
            continue
        rates = [Fraction(sum(ws), len(ws)) for ws in by_problem.values()]
        m = len(rates)
        rate = sum(rates, Fraction(0)) / m
        title = f"{k} obstacles: {fixed(rate * 100)}% over {m} problems"
        whisker = None
        if all(len(ws) == 1 for ws in by_problem.values()):
            solved = sum(ws[0] for ws in by_problem.values())
            title += f" ({solved}/{m} solved)"
            whisker = wilson_interval(solved, m)
        out.append((k, rate, title, whisker))
    return out
