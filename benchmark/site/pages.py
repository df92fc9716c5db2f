"""Template contexts for the index, paper, run, problem and comparison pages.

Everything here turns runs and stats into plain values (strings already formatted by
`formatting`, numbers for sorting); the templates only lay them out.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from benchmark.paper.reported import reported_interval, reported_rates
from benchmark.paper.tables import PaperTable, PaperTables, implausible_means, pooled
from benchmark.paper.transcripts import one_denominator
from benchmark.problems.model import ID_PATTERN, Problem
from benchmark.runs import inference
from benchmark.runs.metrics import (
    HANDCRAFTED_ORDER,
    group_key,
    group_order,
    stats,
)
from benchmark.runs.table import display_name
from benchmark.site.charts import failure_chart, obstacle_chart
from benchmark.site.comparisons import interval_points, pair_file, signed_points
from benchmark.site.costplot import cost_plot, cost_points
from benchmark.site.costs import cost_cells, load_prices
from benchmark.site.differs import run_differences
from benchmark.site.formatting import count, fixed, interval, p_value, percent
from benchmark.site.front import front_summaries, table_name
from benchmark.site.kcurves import success_at_k_charts
from benchmark.site.one_denominator import not_recheckable_counts
from benchmark.site.runinfo import SiteRun, reproduce_command, reproduce_download
from benchmark.site.svg import map_svg
from benchmark.site.template_view import finetune_context, template_cells
from benchmark.site.training_view import training_context
from benchmark.site.transcribed_view import attach_paper_columns, disagreement_rows
from benchmark.site.trials import obstacle_points, trial_cells, trials_note
from benchmark.site.weights import identity_cells

if TYPE_CHECKING:
    from benchmark.site.board import Row, SuiteSection, TrackTable
    from benchmark.site.pairs import PairTest

SUITE_LABELS = {"handcrafted": "Handcrafted problems", "random": "Random problems (hintbench's "
                "generator)", "paper-random": "The paper's random problems",
                "handcrafted-r": "Handcrafted problems for a disc robot (hintbench's extension)",
                "random-r": "Random problems for a disc robot (hintbench's extension)"}
DISC_SUITES = ("handcrafted-r", "random-r")  # hintbench's extension (issue 31)
STATUS_TEXT = {"verified": "verified", "failed": "failed verification", "local": "local",
               "transcribed": "transcribed, re-checked", "reported": "reported"}

OBS_ROWS = tuple(f"{k} Obs" for k in range(1, 6))
PAPER_ROWS = (*HANDCRAFTED_ORDER, *OBS_ROWS)


# --- shared helpers ------------------------------------------------------------------------


def episode_href(run_id: str, problem: str, trial: int) -> str:
    return f"runs/{run_id}/{problem}/trial-{trial}.html"


def is_page_safe(summary: Mapping[str, Any]) -> bool:
    """Problem ids and trials that may name files (a damaged run.json cannot escape the site)."""
    pid, trial = summary.get("problem"), summary.get("trial")
    return (isinstance(pid, str) and bool(ID_PATTERN.match(pid)) and isinstance(trial, int)
            and not isinstance(trial, bool) and 0 <= trial < 100_000)


def stat_cells(s: Mapping[str, Any] | None) -> dict[str, Any]:
    """A Stats dict as display strings, plus numbers to sort by."""
    s = s or {}
    n, k = s.get("n") or 0, s.get("successes") or 0
    tokens = s.get("tokens") or {}
    total_tokens = (tokens.get("prompt", 0) + tokens.get("completion", 0)) if tokens else None
    rate = s.get("format_error_rate")
    return {
        "s": percent(k, n), "s_int": fixed(Fraction(100 * k, n), 0) if n else "-",
        "s_sort": float(Fraction(k, n)) if n else -1.0,
        "wilson": interval(s.get("wilson_95")), "n": n, "successes": k,
        "errors": s.get("errors") or 0,
        "N": fixed(s.get("mean_N")), "PL": fixed(s.get("mean_PL")),
        "wp": fixed(s.get("mean_waypoints")), "ratio": fixed(s.get("mean_length_ratio"), 2),
        "fmt": fixed(Fraction(rate) * 100, 1) if rate is not None else "-",
        "fmt_sort": rate if rate is not None else -1.0,
        "tokens": count(total_tokens), "tokens_sort": total_tokens if total_tokens is not None
        else -1,
    }


def printed_number(x: float | None) -> str:
    """A number from the paper's tables as printed: 2.33 stays 2.33, 1.0 stays 1.0."""
    if x is None:
        return "-"
    text = repr(float(x))
    return text if "." in text else f"{text}.0"


def episode_run(run: SiteRun) -> dict[str, Any]:
    """What an episode page shows of its run: identity and status, nothing computed from the
    board or the run's intervals (so the episode pages can start before either exists)."""
    return {"id": run.id, "href": f"runs/{run.id}/index.html", "model": run.model,
            "preset": run.preset, "status": run.status}


def run_row(run: SiteRun) -> dict[str, Any]:
    """The run's identity and overall numbers (display strings and sort keys)."""
    cells = stat_cells(run.results.get("overall"))
    score = run.overall_score
    ivl = run.overall_interval
    return {
        "id": run.id, "href": f"runs/{run.id}/index.html", "model": run.model,
        "provider": run.provider, "served_by": run.served_by, "preset": run.preset,
        "suites": run.suites, "benchmark_version": run.benchmark_version, "date": run.date,
        "status": run.status, "status_text": STATUS_TEXT.get(run.status, run.status),
        "failure": run.source.failure, "fine_tuned_on": run.fine_tuned_label,
        "reference": run.is_reference, "not_ranked": run.not_ranked_because,
        "score": fixed(score * 100, 1) if score is not None else "-",
        "interval": interval_text(ivl), "interval_method": ivl.method if ivl else "",
        "approximate": bool(ivl and ivl.approximate),
        **cells,
    }


def interval_text(ivl: inference.Interval | None) -> str:
    """A 95% interval of a proportion in percent, "49.0-82.0"; "-" when there is none."""
    if ivl is None:
        return "-"
    return interval([float(ivl.lo), float(ivl.hi)])


def board_row(row: Row, kind: str, suite: str) -> dict[str, Any]:
    """One row of a track table: `kind` is "ranked", "reference" or "unranked"."""
    run = row.run
    s = (run.results.get("suites") or {}).get(suite) or {}
    n_problems = len(run.rates.get(suite, {}))
    return {
        "kind": kind, "rank": row.rank, "id": run.id, "href": f"runs/{run.id}/index.html",
        "model": run.model, "preset": run.preset, "served_by": run.served_by,
        "sdk": run.provider, "status": run.status,
        "status_text": STATUS_TEXT.get(run.status, run.status), "note": row.note,
        "failure": run.source.failure,
        "s": fixed(row.score * 100, 1) if row.score is not None else "-",
        "s_sort": float(row.score) if row.score is not None else -1.0,
        "interval": interval_text(row.interval),
        "method": row.interval.method if row.interval else "",
        "approximate": bool(row.interval and row.interval.approximate),
        "spl": fixed(row.spl * 100, 1) if row.spl is not None else "-",
        "spl_sort": float(row.spl) if row.spl is not None else -1.0,
        "spl_interval": interval_text(row.spl_interval),
        "spl_method": row.spl_interval.method if row.spl_interval else "",
        "spl_approximate": bool(row.spl_interval and row.spl_interval.approximate),
        # N and PL are means over the successes only: shown, never a sort key (see docs).
        "problems": n_problems, "episodes": s.get("n") or 0, "errors": s.get("errors") or 0,
        "N": fixed(s.get("mean_N")), "PL": fixed(s.get("mean_PL")),
        "tie_group": row.tie_group or "", "fine_tuned_on": run.fine_tuned_label,
        "date": run.date, **cost_cells(run), **identity_cells(run),  # served_by: the honest one
        **template_cells(run, suite),
    }


def _effect_interval(test: PairTest) -> str:
    """The paired interval, or "-" where it has zero width (the verdict says why)."""
    if test.difference is None or test.difference.lo == test.difference.hi:
        return "-"
    return interval_points(test)


def _effect_numbers(e: dict[str, Any]) -> dict[str, Any]:
    test = e["test"]
    return {"interval": _effect_interval(test), "p": p_value(test.p), "q": p_value(test.q),
            "p_raw": test.p, "p_holm": test.q, "problems": test.problems,
            "differing": test.differing, "verdict": e["verdict"]}


def track_context(table: TrackTable) -> dict[str, Any]:
    rows = ([board_row(r, "ranked", table.suite) for r in table.ranked]
            + [board_row(r, "reference", table.suite) for r in table.references]
            + [board_row(r, "unranked", table.suite) for r in table.unranked])
    effects = [{"model": e["model"], "a": e["a"].id, "b": e["b"].id,
                "a_href": f"runs/{e['a'].id}/index.html", "b_href": f"runs/{e['b'].id}/index.html",
                "preset_a": e["preset_a"], "preset_b": e["preset_b"],
                "a_s": _score_text(e["a"], table.suite), "b_s": _score_text(e["b"], table.suite),
                "difference": signed_points((e["a"].suite_score(table.suite) or 0)
                                            - (e["b"].suite_score(table.suite) or 0)),
                **_effect_numbers(e)}
               for e in table.preset_effects]
    return {"key": table.key, "suite": table.suite, "standard": table.standard,
            "name": table_name(table), "differs": table.differs, "rows": rows,
            "effects": effects,
            "problems": table.problems, "smallest_p": p_value(table.smallest_p),
            "ranked": len(table.ranked), "price_as_of": load_prices().as_of,
            "cost_plot": cost_plot(cost_points(table), table_name(table), load_prices().as_of)}


def format_effect_context(effect: dict[str, Any], suite: str) -> dict[str, Any]:
    """One row of "does structured output help?": json minus text, in percentage points."""
    js, text = effect["json"], effect["text"]
    score = {r.id: r.suite_score(suite) for r in (js, text)}
    return {"model": effect["model"], "preset": effect["preset"],
            "dialect": effect["dialect"] or "", "served_note": effect.get("served_note"),
            "json": js.id, "json_href": f"runs/{js.id}/index.html",
            "text": text.id, "text_href": f"runs/{text.id}/index.html",
            "json_s": fixed(score[js.id] * 100, 1) if score[js.id] is not None else "-",
            "text_s": fixed(score[text.id] * 100, 1) if score[text.id] is not None else "-",
            "json_format_rate": _format_rate(js, suite), "text_format_rate": _format_rate(text, suite),
            "json_last_failures": _last_failures(js, suite),
            "text_last_failures": _last_failures(text, suite),
            "difference": signed_points((score[js.id] or 0) - (score[text.id] or 0)),
            **_effect_numbers(effect)}


def _score_text(run: SiteRun, suite: str) -> str:
    score = run.suite_score(suite)
    return fixed(score * 100, 1) if score is not None else "-"


def _last_failures(run: SiteRun, suite: str) -> str:
    """Why a suite's failed episodes failed at their last proposal: "collision 40, goal 3"."""
    s = (run.results.get("suites") or {}).get(suite) or {}
    counts = sorted(((n, reason) for reason, n in (s.get("failure_breakdown") or {}).items()
                     if n), key=lambda x: (-x[0], x[1]))
    return ", ".join(f"{reason} {n}" for n, reason in counts) or "none"


def _format_rate(run: SiteRun, suite: str) -> str:
    """The share of a suite's proposals that were format errors, as a percentage."""
    s = (run.results.get("suites") or {}).get(suite) or {}
    proposals, errors = s.get("proposals") or 0, s.get("format_errors") or 0
    return f"{100 * errors / proposals:.0f}%" if proposals else "-"


def reported_rows(paper: PaperTables) -> list[dict[str, Any]]:
    """One row per (paper table, model column): S% as hintbench scores a run (the equal-weight
    mean of the suites' problem means, which for 10 x 10 + 100 x 1 episodes is the pooled
    rate), its interval over problems (`benchmark.paper.reported`), and n = problems."""
    rows = []
    for table in paper.tables:
        for i, column in enumerate(table.columns):
            p = pooled(table, i)
            rates = reported_rates(table, i)
            ivl = reported_interval(table, i)
            rows.append({
                "table": table.number, "table_id": table.id, "model": column.model,
                "model_as_printed": column.model_as_printed, "provider": column.provider,
                "preset": table.preset, "fine_tuned": column.fine_tuned,
                "s": percent(p["successes"], p["n"]), "s_sort": p["success_rate"] or 0.0,
                "interval": interval_text(ivl), "interval_bounds": ivl,
                "method": ivl.method if ivl else "",
                "approximate": bool(ivl and ivl.approximate),
                "problems": sum(len(r) for r in rates.values()), "episodes": p["n"],
                "successes": p["successes"],
                "N": fixed(p["mean_N"]), "wp": fixed(p["mean_waypoints"]),
                "mean_N": p["mean_N"], "mean_waypoints": p["mean_waypoints"],
                "suites": ["handcrafted", "paper-random"], "status": "reported",
                "href": f"paper.html#table-{table.number.lower()}",
                "caveats": list(column.caveats),
            })
    return rows


# --- index -----------------------------------------------------------------------------------


def _rate(k: int, n: int) -> float | None:
    return float(round(Fraction(k, n), 6)) if n else None


def transcribed_rows(runs: Sequence[SiteRun], paper: PaperTables) -> list[dict[str, Any]]:
    """The paper's own stored runs: per obstacle count, over all of its episodes (one
    denominator, `transcripts.one_denominator`), S% as the framework recorded it, S%
    re-checked exactly under its semantics and with the workspace checked, how many episodes
    could not be re-checked, and the printed S% of the table column the run is compared with."""
    out = []
    for run in runs:
        info = run.source.doc.get("transcribed") if run.source.kind == "transcribed" else None
        if not info:
            continue
        compared = info.get("compared_with") or {}
        table = next((t for t in paper.tables if t.number == compared.get("table")), None)
        rows = []
        for r in one_denominator(run.episodes):
            key, n = f"{r['n_obstacles']} Obs", r["episodes"]
            cell = table.cell(key, compared.get("column", "")) if table else None
            rows.append({
                "label": key, "episodes": n, "recheckable": n - r["not_recheckable"],
                "not_recheckable": r["not_recheckable"],
                "unchecked_successes": r["unchecked_successes"],
                "values": {  # the exact rates, for leaderboard.csv / .json
                    "score": _rate(r["exact_successes"], n),
                    "score_recorded": _rate(r["recorded_successes"], n),
                    "score_framework_semantics": _rate(r["framework_semantics_successes"], n),
                    "score_printed": None if cell is None or cell.s_pct is None
                    else float(round(Fraction(cell.s_pct) / 100, 6))},
                "recorded": percent(r["recorded_successes"], n, 0),
                "framework": percent(r["framework_semantics_successes"], n, 0),
                "exact": percent(r["exact_successes"], n, 0),
                "printed": "-" if cell is None or cell.s_pct is None else str(cell.s_pct),
                "matches": cell is not None and cell.s_pct is not None and n > 0
                and Fraction(100 * r["recorded_successes"], n) == cell.s_pct,
            })
        out.append({"id": run.id, "href": f"runs/{run.id}/index.html", "label": info["label"],
                    "preset": run.preset, "status": run.status,
                    "status_text": STATUS_TEXT.get(run.status, run.status),
                    "compared": compared.get("label", ""), "table": compared.get("table"),
                    "rows": rows,
                    "all_match": all(r["matches"] for r in rows),
                    "disagreements": len(info.get("disagreements") or []),
                    "proposals": info.get("proposals_rechecked", 0),
                    "recheckable": info.get("episodes_recheckable", 0),
                    "episodes": len(run.episodes), "failure": run.source.failure})
    return out


def index_context(sections: Sequence[SuiteSection], runs: Sequence[SiteRun],
                  paper: PaperTables) -> dict[str, Any]:
    reported = reported_rows(paper)
    suites: list[dict[str, Any]] = [
        {"suite": sec.suite, "label": SUITE_LABELS.get(sec.suite, sec.suite),
         "tables": [track_context(t) for t in sec.tables],
         "format_effects": [format_effect_context(e, sec.suite) for e in sec.format_effects],
         "finetune": finetune_context(sec)}
        for sec in sections]
    all_rows = [r for sec in suites for t in sec["tables"] for r in t["rows"]]
    options = {
        "model": sorted({r["model"] for r in all_rows} | {r["model"] for r in reported}),
        "preset": sorted({r["preset"] for r in all_rows} | {r["preset"] for r in reported}),
        "status": [s for s in ("verified", "failed", "local", "transcribed", "reported")
                   if any(r["status"] == s for r in all_rows + reported)],
    }
    return {"suites": suites, "reported": reported, "options": options,
            "answers": [{**a, "label": SUITE_LABELS.get(a["suite"], a["suite"])}
                        for a in front_summaries(sections, paper)],
            "transcribed": transcribed_rows(runs, paper), "runs": len(runs), "alpha": "0.05"}


# --- paper view ------------------------------------------------------------------------------


def _paper_group(run: SiteRun, row: str) -> tuple[str | None, dict[str, Any] | None]:
    groups = run.results.get("groups") or {}
    if row in HANDCRAFTED_ORDER:
        return (row, groups.get(row)) if row in groups else (None, None)
    for suite in ("random", "paper-random"):
        key = f"{suite}:{row}"
        if key in groups:
            return key, groups[key]
    return None, None


def paper_section(table: PaperTable, runs: Sequence[SiteRun], caveat_ids: dict[str, int]
                  ) -> dict[str, Any]:
    """One paper table with the matching runs' column groups beside the reported ones."""
    flagged_fields: dict[tuple[str, str], set[str]] = {}
    for r, m, which in implausible_means(table):
        flagged_fields.setdefault((r, m), set()).add(which)
    rows = []
    for paper_row in table.rows:
        reported = []
        for column, cell in zip(table.columns, paper_row.cells, strict=True):
            marks = sorted({caveat_ids[c] for c in cell.caveats if c in caveat_ids})
            odd = flagged_fields.get((paper_row.key, column.model), set())
            reported.append({"s": "-" if cell.s_pct is None else str(cell.s_pct),
                             "N": printed_number(cell.N),
                             "N_odd": "N" in odd, "PL_odd": "PL" in odd,
                             "PL": printed_number(cell.PL),
                             "marks": marks})
        mine = []
        for run in runs:
            key, s = _paper_group(run, paper_row.key)
            cells = stat_cells(s) if s else None
            mine.append({"key": key, "cells": cells})
        label = display_name(paper_row.key) if paper_row.key in HANDCRAFTED_ORDER else paper_row.key
        rows.append({"key": paper_row.key, "label": label, "printed": paper_row.label_as_printed,
                     "problem_href": f"problems/{paper_row.key}.html"
                     if paper_row.key in HANDCRAFTED_ORDER else None,
                     "reported": reported, "runs": mine})
    return {
        "id": f"table-{table.number.lower()}", "number": table.number, "label": table.label,
        "preset": table.preset, "caption": table.caption,
        "columns": [{"model": c.model, "printed": c.model_as_printed,
                     "marks": sorted({caveat_ids[x] for x in c.caveats if x in caveat_ids})}
                    for c in table.columns],
        "runs": [{"id": r.id, "href": f"runs/{r.id}/index.html", "status": r.status,
                  "model": r.model, "fine_tuned_on": r.fine_tuned_label,
                  "differs": run_differences(r)} for r in runs],
        "rows": rows,
    }


def paper_context(runs: Sequence[SiteRun], paper: PaperTables) -> dict[str, Any]:
    caveat_ids = {key: i for i, key in enumerate(sorted(paper.caveats), start=1)}
    sections = []
    for table in paper.tables:
        fine_tuned = any(c.fine_tuned for c in table.columns)
        matching = [r for r in runs if r.preset == table.preset and r.source.kind != "transcribed"
                    and bool(r.fine_tuned_on) == fine_tuned]
        sections.append(paper_section(table, matching, caveat_ids))
    attach_paper_columns(sections, runs)  # each transcribed run beside its reported column
    transcribed = transcribed_rows(runs, paper)
    for section in sections:  # each points at the transcribed runs of its columns, below
        section["transcribed"] = [t for t in transcribed if t["table"] == section["number"]]
    return {"sections": sections, "source": paper.source, "pl_unit": paper.pl_unit,
            "pl_mark": caveat_ids.get("pl-waypoints", ""),
            "transcribed": transcribed,
            # Only when a disc robot's run is on the site, so a point-only site is unchanged.
            "disc_suites": any(s in DISC_SUITES for run in runs for s in run.suite_names),
            "caveats": [{"n": caveat_ids[k], "id": k, "text": paper.caveats[k]}
                        for k in sorted(paper.caveats)]}


# --- run page --------------------------------------------------------------------------------


def _flatten(prefix: str, value: Any, out: list[tuple[str, str]]) -> None:
    if isinstance(value, Mapping):
        for k in sorted(value):
            _flatten(f"{prefix}.{k}" if prefix else str(k), value[k], out)
    elif isinstance(value, list | tuple):
        out.append((prefix, ", ".join(str(v) for v in value) if value else "[]"))
    elif isinstance(value, bool):
        out.append((prefix, "true" if value else "false"))
    else:
        out.append((prefix, "null" if value is None else str(value)))


def flat(value: Mapping[str, Any]) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    _flatten("", value, out)
    return out


def _tracks_of(run: SiteRun, sections: Sequence[SuiteSection]) -> list[dict[str, Any]]:
    """The run's place in every track table it appears in, with its comparisons there."""
    out = []
    for sec in sections:
        for table in sec.tables:
            kinds = (("ranked", table.ranked), ("reference", table.references),
                     ("unranked", table.unranked))
            mine = next(((k, r) for k, rows in kinds for r in rows if r.run.id == run.id), None)
            if mine is None:
                continue
            kind, row = mine
            comparisons = []
            for (a, b), test in table.pairs.items():
                if run.id not in (a, b):
                    continue
                other = b if a == run.id else a
                comparisons.append({"other": other, "href": pair_file(table.key, a, b),
                                    "p": p_value(test.p), "q": p_value(test.q),
                                    "significant": test.q < 0.05,
                                    "difference": interval_points(test) if a == run.id else
                                    "see the pair page"})
            out.append({"suite": sec.suite, "label": SUITE_LABELS.get(sec.suite, sec.suite),
                        "key": table.key, "standard": table.standard, "differs": table.differs,
                        "row": board_row(row, kind, sec.suite), "comparisons": comparisons})
    return out


def run_context(run: SiteRun, paper: PaperTables, sections: Sequence[SuiteSection]
                ) -> dict[str, Any]:
    groups = run.results.get("groups") or {}
    episodes_by_group: dict[str, list[dict[str, Any]]] = {}
    for e in run.episodes:
        episodes_by_group.setdefault(group_key(e), []).append(e)
    table_iv = None
    if run.fine_tuned_on:
        table_iv = next((t for t in paper.tables if any(c.fine_tuned for c in t.columns)), None)
    rows = []
    for key in group_order(groups):
        reported = None
        if table_iv is not None:
            row_key = key.partition(":")[2] if ":" in key else key
            cell = table_iv.cell(row_key, table_iv.columns[0].model)
            if cell is not None:
                reported = {"s": str(cell.s_pct), "N": printed_number(cell.N),
                            "PL": printed_number(cell.PL)}
        rows.append({
            "key": key, "label": display_name(key),
            "problem_href": f"problems/{key}.html" if ":" not in key else None,
            "cells": stat_cells(groups[key]), "reported": reported,
            "trials": trial_cells(run, key, episodes_by_group.get(key, [])),
            "episodes": [{"problem": e["problem"], "trial": e["trial"],
                          "outcome": e["outcome"], "N": e.get("N"),
                          "href": episode_href(run.id, e["problem"], e["trial"])
                          if run.has_transcripts and is_page_safe(e) else None}
                         for e in episodes_by_group.get(key, [])],
        })
    overall = run.results.get("overall") or {}
    failed = (overall.get("n") or 0) - (overall.get("successes") or 0)
    command, offline = reproduce_command(run)
    per_suite = []
    for suite in run.suite_names:
        score, ivl = run.suite_score(suite), run.suite_interval(suite)
        s = (run.results.get("suites") or {}).get(suite) or {}
        per_suite.append({"suite": suite, "label": SUITE_LABELS.get(suite, suite),
                          "s": fixed(score * 100, 1) if score is not None else "-",
                          "interval": interval_text(ivl), "method": ivl.method if ivl else "",
                          "approximate": bool(ivl and ivl.approximate),
                          **_spl_cells(run, suite), **template_cells(run, suite),
                          "problems": len(run.rates.get(suite, {})), "episodes": s.get("n") or 0,
                          "errors": s.get("errors") or 0, "pooled": percent(
                              s.get("successes") or 0, s.get("n") or 0)})
    hashes = {"run_hash": run.source.run_hash,
              "template_hash": run.manifest.get("template_hash"),
              "problems_hash": run.manifest.get("problems_hash"),
              **{f"suite:{k}": v for k, v in sorted((run.manifest.get("suites") or {}).items())}}
    manifest = {k: v for k, v in run.manifest.items() if k not in ("packages", "suites")}
    return {
        "run": run_row(run), "rows": rows, "table_iv": table_iv is not None,
        "per_suite": per_suite, "tracks": _tracks_of(run, sections),
        "trials_note": trials_note(run),
        "charts": {"k_suites": success_at_k_charts(run.episodes, run.suite_names, SUITE_LABELS),
                   "obstacles": obstacle_chart(obstacle_points(run)),
                   "failures": failure_chart(overall.get("failure_breakdown") or {}, failed)},
        "failure_breakdown": sorted((overall.get("failure_breakdown") or {}).items()),
        "failed": failed,
        "command": command, "offline": offline, "source": run.source.shown_path,
        "download": reproduce_download(run),
        "kind": run.source.kind, "failure": run.source.failure,
        "config": flat(run.config), "manifest": flat(manifest),
        "packages": [(k, "not installed" if v is None else v)
                     for k, v in sorted((run.manifest.get("packages") or {}).items())],
        "hashes": [(k, v) for k, v in hashes.items() if v],
        "recording": {
            "model_sent": run.recording.get("model_sent"),
            "models_reported": list(run.recording.get("models_reported") or []),
            "base_url": run.recording.get("base_url"),
            "served_by": run.served_by, **identity_cells(run),
            "retry_policy": flat(run.recording.get("retry_policy") or {}),
        } if run.recording else None,
        "transcribed": _transcribed_context(run), "training": training_context(run),
    }


def _spl_cells(run: SiteRun, suite: str) -> dict[str, Any]:
    spl, ivl = run.suite_spl(suite), run.suite_spl_interval(suite)
    return {"spl": fixed(spl * 100, 1) if spl is not None else "-",
            "spl_interval": interval_text(ivl), "spl_method": ivl.method if ivl else "",
            "spl_approximate": bool(ivl and ivl.approximate)}


def _transcribed_context(run: SiteRun) -> dict[str, Any] | None:
    info = run.source.doc.get("transcribed") if run.source.kind == "transcribed" else None
    if not info:
        return None
    return {"label": info.get("label"), "not": list(info.get("what_it_is_not") or []),
            "semantics": info.get("framework_semantics"), "source": info.get("source"),
            "model_label": info.get("model_label"), "model_sent": info.get("model_sent"),
            "strategy": info.get("strategy"),
            "disagreements": disagreement_rows(run, [
                {**d, "href": episode_href(run.id, d["problem"], 0)
                 if is_page_safe({"problem": d["problem"], "trial": 0}) else None}
                for d in info.get("disagreements") or []]),
            "counts": not_recheckable_counts(run.episodes),
            "not_recheckable": [{"problem": e["problem"],
                                 "why": e.get("not_recheckable_because", ""),
                                 "framework": (e.get("framework") or {}).get("outcome_line", "")}
                                for e in run.episodes if e.get("recheckable") is False]}


# --- problem page ----------------------------------------------------------------------------


def problem_context(problem: Problem, runs: Sequence[SiteRun]) -> dict[str, Any]:
    diff = problem.difficulty or {}
    oracle = [(Fraction(str(x)), Fraction(str(y))) for x, y in diff.get("certificate") or []]
    outcomes = []
    for run in runs:
        eps = run.episodes_of(problem.id)
        if not eps:
            continue
        s = stats(eps)
        outcomes.append({
            "run": run.id, "href": f"runs/{run.id}/index.html", "status": run.status,
            "model": run.model, "preset": run.preset, "cells": stat_cells(s),
            "episodes": [{"trial": e["trial"], "outcome": e["outcome"], "N": e.get("N"),
                          "href": episode_href(run.id, problem.id, e["trial"])
                          if run.has_transcripts and is_page_safe(e) else None} for e in eps],
        })
    return {
        "problem": problem, "map": map_svg(problem, oracle=oracle or None, css_class="map big",
                                           label=f"{problem.name} with the oracle path"),
        "difficulty": [(k, str(diff[k])) for k in ("oracle_segments", "oracle_length",
                                                   "fewest_segments", "clearance",
                                                   "workspace_check") if k in diff],
        "source": flat(problem.source), "outcomes": outcomes,
        "label": display_name(problem.id),
    }
