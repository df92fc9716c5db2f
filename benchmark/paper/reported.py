"""Problem-level intervals for the paper's reported columns, from what the paper prints.

The paper's Tables I-IV (`tables.json`, transcribed from paper.tex: `table:collision_hints`,
`table:all_hints`, `table:vision_results`, `table:fine_tuning`) print, for every model column:

* one success rate per handcrafted problem, over its 10 trials: that problem's rate, k/10;
* per obstacle count ("1 Obs".."5 Obs"), the share of its 20 random problems solved in one
  trial each: 20 problems whose rates are 0 or 1, with the printed count of ones.

Which random problem was solved is not printed, and the score does not need it: the suite's
S% is the mean of its problems' rates, and the bootstrap resamples those rates. So a reported
column gets the same stratified problem-level bootstrap as a run (`inference.score_interval`),
with n = problems (10 handcrafted + 100 random), never the 200 pooled episodes.
"""

from __future__ import annotations

from fractions import Fraction

from benchmark.paper.tables import PaperTable
from benchmark.runs import inference

__all__ = ["reported_interval", "reported_rates", "reported_seed"]

SUITE_OF_KIND = {"handcrafted": "handcrafted", "random": "paper-random"}


def reported_rates(table: PaperTable, column: int) -> dict[str, dict[str, Fraction]]:
    """suite -> problem -> success rate, as the paper prints them for one column.

    A random row of r episodes with k successes becomes k problems at rate 1 and r - k at 0
    (their order is not printed and does not matter to the score or its bootstrap)."""
    out: dict[str, dict[str, Fraction]] = {}
    for row in table.rows:
        suite = SUITE_OF_KIND.get(row.kind)
        if suite is None or row.episodes <= 0:
            continue
        k = row.cells[column].successes(row.episodes)
        if row.kind == "handcrafted":
            out.setdefault(suite, {})[row.key] = Fraction(k, row.episodes)
        else:
            cell = out.setdefault(suite, {})
            for i in range(row.episodes):
                cell[f"{row.key}-{i + 1:02d}"] = Fraction(1 if i < k else 0)
    return out


def reported_seed(table: PaperTable, column: int) -> int:
    """The bootstrap's seed: fixed by the table and the column, so builds stay byte-identical."""
    return inference.seed_from("paper", table.id, table.columns[column].model)


def reported_interval(table: PaperTable, column: int) -> inference.Interval | None:
    """The 95% interval of a reported column's S%, resampling whole problems within suites."""
    return inference.score_interval(reported_rates(table, column), reported_seed(table, column))
