"""Result tables in the layout of the paper's Table I (`table:collision_hints`).

Rows are the groups of `metrics.group_order` (the handcrafted problems by the names the paper
prints, then "1 Obs".. for the random suite and "paper 1 Obs".. for paper-random, then any
other problem), closed by an "Overall" row. Each run is a column group:

    S%   success rate as an integer percentage (half up), "90 (2 err)" when error episodes were
         excluded, "-" when no episode counted; the best S% of a row is bold (terminal only)
    n    the episodes S% is over (errors excluded)
    N    mean proposal index of the success (1 = first try), one decimal, "-" if no success
    PL   mean segments of the found path, one decimal, "-" if no success

A cell is blank where a run has no episode of that group at all.
"""

from __future__ import annotations

import copy
import io
from collections.abc import Mapping, Sequence
from decimal import ROUND_HALF_UP, Decimal
from fractions import Fraction
from typing import Any

from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text

from benchmark.runs.metrics import COUNT_SUITES, HANDCRAFTED_ORDER, group_order

__all__ = [
    "DISPLAY_NAMES",
    "display_name",
    "run_label",
    "results_table",
    "format_results_text",
    "results_json",
]

DISPLAY_NAMES = dict(
    zip(
        HANDCRAFTED_ORDER,
        ("Box B.", "Easy", "Wall", "Box", "Canyon", "D. Wall", "Curve", "Spiral", "Maze", "Scots"),
        strict=True,
    )
)
# handcrafted-r's problems (issue 31): the same names, marked as the disc robot's.
DISPLAY_NAMES.update({f"{pid}-disc": f"{name} (disc)" for pid, name in list(DISPLAY_NAMES.items())})
_SUITE_PREFIX = {"random": "", "paper-random": "paper ", "random-r": "disc "}
TEXT_WIDTH = 160
_CAPTION = (
    "S%: success rate over n episodes (error episodes excluded, counted as err); "
    "N: mean proposals to the success; PL: mean segments of the found path."
)

Run = tuple[str, Mapping[str, Any]]
_HEADS = ("S%", "n", "N", "PL")


def run_label(config: Mapping[str, Any]) -> str:
    """A run's column heading: `MODEL / PRESET`, then the answer format when it is not text
    (`/ json`, `/ json (llama-cpp)`), since a json run answers a differently worded prompt."""
    label = f"{config['model']} / {config['preset']}"
    if config.get("answer_format", "text") != "text":
        label += f" / {config['answer_format']}"
        dialect = config.get("structured_dialect")
        if dialect not in (None, "openai"):
            label += f" ({dialect})"
    return label


def display_name(key: str) -> str:
    """The row label of a group key: "Box B.", ..., "3 Obs", "paper 3 Obs", else the key."""
    if key in DISPLAY_NAMES:
        return DISPLAY_NAMES[key]
    suite, sep, rest = key.partition(":")
    if sep and suite in COUNT_SUITES and rest.endswith(" Obs"):
        return _SUITE_PREFIX[suite] + rest
    return key


def _category(key: str) -> int:
    if key in DISPLAY_NAMES:
        return 0
    suite, sep, _ = key.partition(":")
    if sep and suite in COUNT_SUITES:
        return 1 + COUNT_SUITES.index(suite)
    return 1 + len(COUNT_SUITES)


def _one_decimal(x: float | None) -> str:
    if x is None:
        return "-"
    return str(Decimal(repr(float(x))).quantize(Decimal("0.1"), rounding=ROUND_HALF_UP))


def _percent(stats: Mapping[str, Any]) -> str:
    n, errors = stats.get("n", 0), stats.get("errors", 0)
    if n:
        pct = Fraction(100 * stats.get("successes", 0), n)
        text = str(int(pct + Fraction(1, 2)))  # half up, as printed percentages are
    else:
        text = "-"
    return f"{text} ({errors} err)" if errors else text


def _rate(stats: Mapping[str, Any] | None) -> Fraction | None:
    if not stats or not stats.get("n"):
        return None
    return Fraction(stats.get("successes", 0), stats["n"])


def _check_runs(runs: Sequence[Run]) -> list[Run]:
    out = []
    for item in runs:
        try:
            label, agg = item
        except (TypeError, ValueError):
            raise ValueError(f"a run must be a (label, aggregate) pair, got {item!r}") from None
        if not isinstance(label, str) or not isinstance(agg, Mapping):
            raise ValueError(f"a run must be a (str, aggregate dict) pair, got {item!r}")
        if not isinstance(agg.get("groups", {}), Mapping) or "overall" not in agg:
            raise ValueError(f"run {label!r}: not an aggregate (needs 'overall' and 'groups')")
        out.append((label, agg))
    return out


_GAP = "  "


def _block(parts: Sequence[str], widths: Sequence[int]) -> str:
    return _GAP.join(p.rjust(w) for p, w in zip(parts, widths, strict=True))


def _cells(stats: Mapping[str, Any]) -> list[str]:
    return [
        _percent(stats),
        str(stats.get("n", 0)),
        _one_decimal(stats.get("mean_N")),
        _one_decimal(stats.get("mean_PL")),
    ]


def _build(runs: list[Run], legend: bool) -> Table:
    # One rich column per run, holding a fixed-width "S%  n  N  PL" block, so that the run's
    # label can head its four values like the paper's \multicolumn.
    keys = group_order(k for _, agg in runs for k in agg.get("groups", {}))
    rows: list[tuple[str, list[Mapping[str, Any] | None]]] = [
        (display_name(k), [agg.get("groups", {}).get(k) for _, agg in runs]) for k in keys
    ]
    rows.append(("Overall", [agg.get("overall") for _, agg in runs]))

    widths: list[list[int]] = []
    for j in range(len(runs)):
        w = [len(h) for h in _HEADS]
        for _, per_run in rows:
            s = per_run[j]
            if s is not None:
                w = [max(a, len(c)) for a, c in zip(w, _cells(s), strict=True)]
        widths.append(w)

    table = Table(box=box.SIMPLE_HEAD, caption_justify="left", pad_edge=False, padding=(0, 2))
    table.add_column(Text("\nProblem"), justify="left", no_wrap=True)
    for i, ((label, _), w) in enumerate(zip(runs, widths, strict=True), start=1):
        heading = f"[{i}]" if legend else label
        table.add_column(
            Text(f"{heading}\n{_block(_HEADS, w)}"),
            justify="center",
            no_wrap=True,
            overflow="ellipsis",
        )
    legend_lines = [f"[{i}] {label}" for i, (label, _) in enumerate(runs, start=1)]
    table.caption = Text("\n".join([*(legend_lines if legend else []), _CAPTION]))

    for index, (name, per_run) in enumerate(rows):
        rates = [_rate(s) for s in per_run]
        best = max((r for r in rates if r is not None), default=None)
        bold_best = len(runs) > 1 and best is not None and best > 0
        cells: list[Text] = [Text(name)]
        for s, r, w in zip(per_run, rates, widths, strict=True):
            if s is None:
                cells.append(Text(" " * len(_block(_HEADS, w))))
                continue
            cell = Text(_block(_cells(s), w))
            if bold_best and r == best:
                cell.stylize("bold", 0, w[0])
            cells.append(cell)
        is_last_group = index == len(rows) - 2
        next_changes = index < len(rows) - 2 and _category(keys[index]) != _category(
            keys[index + 1]
        )
        table.add_row(*cells, end_section=is_last_group or next_changes)
    return table


def results_table(runs: Sequence[Run], *, console_width: int | None = None) -> Table:
    """The paper-layout table of one or more runs, each a (column heading, aggregate) pair.

    With `console_width`, a table that would be wider than it numbers its column groups
    "[1]", "[2]"... and names the runs in the caption instead of in the headings.
    """
    checked = _check_runs(runs)
    table = _build(checked, legend=False)
    if console_width is not None and checked:
        if _natural_width(table) > console_width:
            table = _build(checked, legend=True)
    return table


def _natural_width(table: Table) -> int:
    probe = Console(width=100_000, file=io.StringIO(), color_system=None, legacy_windows=False)
    return probe.measure(table).maximum


def format_results_text(runs: Sequence[Run], *, width: int = TEXT_WIDTH) -> str:
    """`results_table` rendered as plain text (no colour, no styles, trailing spaces trimmed).

    The text is `width` columns wide; a table that does not fit even with its runs numbered
    in a legend is rendered at its natural width instead of being truncated.
    """
    table = results_table(runs, console_width=width)
    console = Console(
        file=io.StringIO(),
        width=max(width, _natural_width(table)),
        color_system=None,
        force_terminal=False,
        force_jupyter=False,
        no_color=True,
        highlight=False,
        emoji=False,
        markup=False,
        legacy_windows=False,
        soft_wrap=False,
    )
    console.print(table)
    text = console.file.getvalue()  # type: ignore[attr-defined]
    return "\n".join(line.rstrip() for line in text.splitlines()) + "\n"


def results_json(runs: Sequence[Run]) -> list[dict[str, Any]]:
    """The runs for `hintbench results --json`: one object per run, groups as an ordered list.

    [{"label": str, "overall": Stats,
      "groups": [{"key": group_key, "name": row label, "stats": Stats}, ...],  # table order
      "suites": {suite: Stats}}, ...]
    """
    out = []
    for label, agg in _check_runs(runs):
        groups = agg.get("groups", {})
        out.append(
            {
                "groups": [
                    {"key": k, "name": display_name(k), "stats": copy.deepcopy(groups[k])}
                    for k in group_order(groups)
                ],
                "label": label,
                "overall": copy.deepcopy(agg["overall"]),
                "suites": copy.deepcopy(dict(agg.get("suites", {}))),
            }
        )
    return out
