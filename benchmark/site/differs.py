"""What a run's settings change from hintbench's standard track, in words a column can show.

The paper view puts hintbench's runs beside the paper's columns; a run recorded with 1 trial,
temperature 0 or json answers is not a run of the paper's settings, and its column says so
visibly (not in a tooltip), once per suite where its suites' tracks differ differently.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from benchmark.site.tracks import short_differences, standard_track

if TYPE_CHECKING:
    from benchmark.site.runinfo import SiteRun

__all__ = ["DEFAULTS_TEXT", "run_differences"]

DEFAULTS_TEXT = "hintbench's defaults"


def run_differences(run: SiteRun) -> list[str]:
    """One line per distinct change set of the run's suites: ["trials 1, temperature 0"], or
    ["handcrafted: trials 1", "random: max tokens 256"] where its suites differ differently,
    or [DEFAULTS_TEXT] where every suite is on its standard track."""
    per_suite = {}
    for suite in run.suite_names:
        track = run.track(suite)
        per_suite[suite] = ", ".join(short_differences(
            track, standard_track(suite, track.get("problems"))))
    distinct = set(per_suite.values())
    if distinct <= {""}:
        return [DEFAULTS_TEXT]
    if len(distinct) == 1:
        return [distinct.pop()]
    return [f"{suite}: {text or DEFAULTS_TEXT}" for suite, text in per_suite.items()]
