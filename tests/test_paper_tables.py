"""The paper's result tables as package data: transcription, caveats, loader and CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from shared_data import PAPER_TEX as PAPER
from shared_data import REFERENCE as REFERENCE_DIR

from benchmark.cli import cli
from benchmark.paper import PL_UNIT, implausible_means, load_tables, pooled
from benchmark.paper.tables import raw_tables
from benchmark.runs.metrics import HANDCRAFTED_ORDER

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = REFERENCE_DIR / "paper_runs_results.json"
ROWS = [*HANDCRAFTED_ORDER, *(f"{k} Obs" for k in range(1, 6))]


# --- shape and edge cases ---------------------------------------------------------------------


def test_four_tables_with_their_presets_and_labels():
    t = load_tables()
    assert [(x.number, x.label, x.preset) for x in t.tables] == [
        ("I", "table:collision_hints", "collision"), ("II", "table:all_hints", "text"),
        ("III", "table:vision_results", "all"), ("IV", "table:fine_tuning", "text")]
    assert t.pl_unit == PL_UNIT == "waypoints"
    assert raw_tables()["schema_version"] == 1


def test_rows_are_hintbench_ids_then_obstacle_counts_with_printed_labels():
    for table in load_tables().tables:
        assert [r.key for r in table.rows] == ROWS
        assert all(len(r.cells) == len(table.columns) for r in table.rows)
        assert [r.episodes for r in table.rows] == [10] * 10 + [20] * 5
    t1, t3, t4 = (load_tables().by_id(i) for i in ("collision_hints", "vision_results",
                                                   "fine_tuning"))
    assert t1.rows[0].label_as_printed == "Box B." and t3.rows[0].label_as_printed == "Box B"
    assert t4.rows[5].label_as_printed == "Diagonal Wall"


def test_a_dash_is_null_and_zero_percent_has_no_means():
    cell = load_tables().by_id("collision_hints").cell("maze", "gpt-4o-2024-08-06")
    assert cell is not None and (cell.s_pct, cell.N, cell.PL) == (0, None, None)
    for table in load_tables().tables:
        for row in table.rows:
            for c in row.cells:
                assert (c.N is None) == (c.PL is None) == (c.s_pct == 0)


def test_models_have_a_canonical_key_and_the_name_as_printed():
    t = load_tables()
    gemini = {(x.number, c.model_as_printed) for x in t.tables for c in x.columns
              if c.model == "gemini-1.5-pro-001"}
    assert gemini == {("I", "Gemini Pro 1.5"), ("II", "Gemini Pro 1.5"), ("III", "Gemini 1.5")}
    models = {c.model for x in t.tables[:3] for c in x.columns}
    assert models == {"gemini-1.5-pro-001", "gpt-4o-2024-08-06", "claude-3-5-sonnet-20240620"}
    (ft,) = t.by_id("fine_tuning").columns
    # No invented model id: the paper gives none for its fine-tuned model.
    assert ft.fine_tuned and ft.base_model == "gpt-4o-2024-08-06"
    assert ft.model == "GPT-4o, fine-tuned (paper)" and not ft.model.startswith("ft:")


# --- known answers ----------------------------------------------------------------------------


@pytest.mark.parametrize("table, row, model, expected", [
    ("collision_hints", "box", "gemini-1.5-pro-001", (90, 10.9, 4.4)),
    ("collision_hints", "scots", "claude-3-5-sonnet-20240620", (10, 11.0, 30.0)),
    ("all_hints", "maze", "gemini-1.5-pro-001", (10, 20.1, 13.0)),
    ("all_hints", "5 Obs", "claude-3-5-sonnet-20240620", (15, 2.33, 8.0)),
    ("vision_results", "4 Obs", "gpt-4o-2024-08-06", (10, 2.0, 5.0)),
    ("fine_tuning", "diagonal-wall", "GPT-4o, fine-tuned (paper)", (30, 10.7, 4.0)),
])
def test_known_cells(table, row, model, expected):
    cell = load_tables().by_id(table).cell(row, model)
    assert cell is not None and (cell.s_pct, cell.N, cell.PL) == expected


def _latex_rows(label: str) -> list[list[str]]:
    text = PAPER.read_text(encoding="utf-8")
    end = text.index(f"\\label{{{label}}}")
    start = text.rindex("\\begin{tabular}", 0, end)
    body = text[start:end]
    rows = []
    for line in body.split("\\\\"):
        line = re.sub(r"\\textbf\{([^}]*)\}", r"\1", line.split("\\midrule")[-1])
        cells = [c.strip() for c in line.split("&")]
        if len(cells) >= 4 and re.fullmatch(r"\d+", cells[1]):
            rows.append(cells[1:])
    return rows


@pytest.mark.skipif(not PAPER.is_file(), reason="../shared/paper/paper.tex is not here")
@pytest.mark.parametrize("table_id", ["collision_hints", "all_hints", "vision_results",
                                      "fine_tuning"])
def test_every_cell_equals_the_latex_source(table_id):
    table = load_tables().by_id(table_id)
    latex = _latex_rows(table.label)
    assert len(latex) == 15
    for row, printed in zip(table.rows, latex, strict=True):
        ours = []
        for c in row.cells:
            ours += [str(c.s_pct), "-" if c.N is None else repr(c.N),
                     "-" if c.PL is None else repr(c.PL)]
        assert [float(x) if x != "-" else x for x in ours] == \
               [float(x) if x != "-" else x for x in printed], row.key


# --- caveats ----------------------------------------------------------------------------------


def test_the_known_caveats_are_recorded():
    caveats = load_tables().caveats
    assert {"pl-waypoints", "n-over-all-trials", "table-iv-repeats-iii",
            "claude-model-id"} <= set(caveats)
    assert "Haiku" in caveats["claude-model-id"] and "20.1" in caveats["n-over-all-trials"]
    claude = [c for t in load_tables().tables for c in t.columns if "claude" in c.model]
    assert claude and all("claude-model-id" in c.caveats for c in claude)


def test_table_iv_obstacle_rows_repeat_table_iii_gemini():
    t3, t4 = load_tables().by_id("vision_results"), load_tables().by_id("fine_tuning")
    for k in range(2, 6):
        a = t3.cell(f"{k} Obs", "gemini-1.5-pro-001")
        b = t4.cell(f"{k} Obs", "GPT-4o, fine-tuned (paper)")
        assert a is not None and b is not None
        assert (a.s_pct, a.N, a.PL) == (b.s_pct, b.N, b.PL)
        assert "table-iv-repeats-iii" in b.caveats


def test_the_maze_gemini_mean_cannot_be_over_successes():
    flagged = implausible_means(load_tables().by_id("all_hints"))
    assert ("maze", "gemini-1.5-pro-001", "N") in flagged
    assert implausible_means(load_tables().by_id("collision_hints")) == []


@pytest.mark.skipif(not REFERENCE.is_file(), reason="../shared/reference is not here")
def test_pl_matches_the_frameworks_waypoint_counts():
    runs = json.loads(REFERENCE.read_text(encoding="utf-8"))
    episodes = runs["gemini-full_path"]["episodes"]
    table = load_tables().by_id("collision_hints")
    for k in range(1, 6):
        wp = [e["path_length_waypoints"] for e in episodes
              if e["n_obstacles"] == k and e["success"]]
        cell = table.cell(f"{k} Obs", "gemini-1.5-pro-001")
        assert cell is not None and cell.PL == round(sum(wp) / len(wp), 1)
        assert cell.s_pct == round(100 * len(wp) / 20)


def test_pooled_columns_count_episodes_not_rows():
    t1 = load_tables().by_id("collision_hints")
    p = pooled(t1, 2)  # Claude
    assert p["n"] == 200
    assert p["successes"] == sum(c.successes(r.episodes) for r in t1.rows
                                 for c in r.cells[2:3])


# --- CLI --------------------------------------------------------------------------------------


def test_cli_prints_the_tables_and_their_json():
    runner = CliRunner()
    text = runner.invoke(cli, ["paper-tables"])
    assert text.exit_code == 0
    assert "Table IV (table:fine_tuning)" in text.output and "Gemini Pro 1.5" in text.output
    assert "waypoints" in text.output
    as_json = runner.invoke(cli, ["paper-tables", "--json"])
    assert as_json.exit_code == 0
    assert json.loads(as_json.output) == raw_tables()
