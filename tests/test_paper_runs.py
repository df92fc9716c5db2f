"""The paper's own stored runs, imported as transcribed runs (`hintbench import-paper-runs`).

Against the reference data when ../shared is present: the committed runs are what the importer
writes (byte for byte), their per-obstacle S% equal numbers computed independently from
paper_runs_full.jsonl with the reference checker (tests/reference_checker.py) on the reference
geometry, the known vertex-contact disagreement is listed, and the recorded outcomes match (or
do not match) the printed columns as the issue says. Without ../shared: the committed runs
re-check (what `site build` does) and a tampered one does not.
"""

from __future__ import annotations

import json
import shutil
from fractions import Fraction
from pathlib import Path

import pytest
from reference_checker import Spec, reference_check
from shared_data import REFERENCE, skip_reason

from benchmark.paper.tables import load_tables
from benchmark.site.collect import recheck_transcribed

ROOT = Path(__file__).resolve().parents[1]
TRANSCRIBED = ROOT / "transcribed"
GEMINI, CLAUDE = "paper-gemini-1.5-pro-collision", "paper-claude-3.5-sonnet-label-text"
FULL = REFERENCE / "paper_runs_full.jsonl"
needs_reference = pytest.mark.skipif(not FULL.is_file(), reason=skip_reason(FULL))


def run_doc(run_id: str) -> dict:
    return json.loads((TRANSCRIBED / run_id / "run.json").read_text(encoding="utf-8"))


# --- without the reference data: what a user's checkout can check --------------------------


def test_both_runs_are_shipped_and_re_check():
    for run_id in (GEMINI, CLAUDE):
        doc = run_doc(run_id)
        assert doc["transcribed"]["kind"] == "transcribed" and len(doc["episodes"]) == 100
        assert recheck_transcribed(TRANSCRIBED / run_id, doc) is None
        assert any("not a replay" in x for x in doc["transcribed"]["what_it_is_not"])


def test_a_tampered_transcript_fails_its_re_check(tmp_path):
    copy = tmp_path / GEMINI
    shutil.copytree(TRANSCRIBED / GEMINI, copy)
    doc = run_doc(GEMINI)
    first = next(e for e in doc["episodes"] if e.get("recheckable"))
    episode = copy / "episodes" / first["problem"] / "trial-0.json"
    transcript = json.loads(episode.read_text())
    transcript["turns"][0]["parsed"] = [["1", "1"], ["19", "19"]]  # another path
    episode.write_text(json.dumps(transcript))
    assert "stored verdict is not the checker's" in recheck_transcribed(copy, doc)


def test_a_site_build_re_checks_a_transcribed_run_once_per_content_and_code(tmp_path,
                                                                            monkeypatch):
    """A passing re-check is kept in the verification cache: the next build of the same
    files under the same hintbench does not re-check, an edited transcript or other sources
    are re-checked again (and a tampered copy fails), and a failure is never kept."""
    from benchmark import verify_cache
    from benchmark.site import collect

    monkeypatch.setenv("HINTBENCH_CACHE_DIR", str(tmp_path / "cache"))
    copy = tmp_path / GEMINI
    shutil.copytree(TRANSCRIBED / GEMINI, copy)
    calls: list[Path] = []
    real = collect.recheck_transcribed

    def counted(path, doc):  # type: ignore[no-untyped-def]
        calls.append(path)
        return real(path, doc)

    monkeypatch.setattr(collect, "recheck_transcribed", counted)

    def status() -> str:
        [source] = collect.collect_runs([copy])
        return source.status

    assert status() == "transcribed" and len(calls) == 1
    assert status() == "transcribed" and len(calls) == 1  # the kept pass: no re-check
    monkeypatch.setattr(verify_cache, "sources_hash", lambda: "other sources")
    assert status() == "transcribed" and len(calls) == 2  # another hintbench re-checks
    doc = run_doc(GEMINI)
    first = next(e for e in doc["episodes"] if e.get("recheckable"))
    episode = copy / "episodes" / first["problem"] / "trial-0.json"
    transcript = json.loads(episode.read_text())
    transcript["turns"][0]["parsed"] = [["1", "1"], ["19", "19"]]
    episode.write_text(json.dumps(transcript))
    assert status() == "failed" and len(calls) == 3
    assert status() == "failed" and len(calls) == 4  # a failure is not kept
    blocked = tmp_path / "a file, not a folder"
    blocked.write_text("")
    monkeypatch.setenv("HINTBENCH_CACHE_DIR", str(blocked))  # a cache that cannot be written
    shutil.copytree(TRANSCRIBED / GEMINI, copy, dirs_exist_ok=True)
    assert status() == "transcribed" and len(calls) == 5  # re-checked; the build goes on


def test_the_known_vertex_contact_is_listed():
    """The "Claude" episode on paper-k3-19: its last path passes exactly through a vertex of
    its first obstacle at (15.1, 16.2); the framework scored it a success."""
    doc = run_doc(CLAUDE)
    [d] = [d for d in doc["transcribed"]["disagreements"] if d["problem"] == "paper-k3-19"]
    assert d["proposal"] == 6 and d["framework"] == "success"
    assert d["exact_framework_semantics"] == "invalid"
    assert "meets obstacle 1 at (15.1, 16.2)" in d["why"]
    [e] = [e for e in doc["episodes"] if e["problem"] == "paper-k3-19"]
    assert e["outcome"] == "failure" and e["framework"]["success"] is True and e["lower_bound"]


def test_episodes_without_paths_or_geometry_are_no_measurement():
    doc = run_doc(CLAUDE)
    missing = [e for e in doc["episodes"] if not e.get("recheckable")]
    # 11 stored no path; 5_Obstacles/random_env_15's geometry is lost.
    assert len(missing) == 12 and all(e["outcome"] == "error" for e in missing)
    assert {e["problem"] for e in missing} >= {"paper-k2-03", "paper-k5-15"}
    assert doc["results"]["overall"]["errors"] == 12


def test_the_recorded_outcomes_against_the_printed_columns():
    tables = load_tables()
    gemini = run_doc(GEMINI)["transcribed"]["per_obstacle"]
    recorded = [100 * r["framework_successes"] // r["episodes"] for r in gemini]
    assert recorded == [95, 95, 75, 45, 30]
    table_i = tables.by_id("collision_hints")
    assert [table_i.cell(f"{k} Obs", "gemini-1.5-pro-001").s_pct for k in range(1, 6)] == recorded
    claude = run_doc(CLAUDE)["transcribed"]["per_obstacle"]
    assert [100 * r["framework_successes"] // r["episodes"] for r in claude] == [55, 35, 20, 10, 15]
    table_ii = tables.by_id("all_hints")
    printed = [table_ii.cell(f"{k} Obs", "claude-3-5-sonnet-20240620").s_pct for k in range(1, 6)]
    assert printed == [100, 75, 60, 20, 15]  # another run: the issue says so, and so do we


# --- with the reference data ------------------------------------------------------------------


def _reference_problems() -> dict[str, Spec]:
    out = {}
    for name in ("paper_random.json", "paper_random_recovered.json"):
        data = json.loads((REFERENCE / name).read_text())
        for key, entry in data.items():
            if key == "_meta":
                continue

            def pts(vs):  # type: ignore[no-untyped-def]
                return tuple((Fraction(str(x)), Fraction(str(y))) for x, y in vs)

            ws = ((-2, -2), (22, -2), (22, 22), (-2, 22))
            out[key] = Spec(pts(entry["init"]), pts(entry["goal"]),
                            tuple((Fraction(x), Fraction(y)) for x, y in ws),
                            tuple(pts(o) for o in entry["obstacles"]))
    return out


@needs_reference
def test_per_obstacle_s_percent_matches_an_independent_recomputation():
    specs = _reference_problems()
    lines = [json.loads(x) for x in FULL.read_text().splitlines() if x.strip()]
    for run, run_id in (("gemini-full_path", GEMINI), ("claude-all-env-ff-random", CLAUDE)):
        expected: dict[int, list[int]] = {}
        for line in (x for x in lines if x["run"] == run):
            spec = specs.get(line["problem_key"])
            if spec is None or not line["paths"]:
                continue
            paths = [[(Fraction(x), Fraction(y)) for x, y in p] for p in line["paths"]]
            loose = any(reference_check(spec, p, False).valid for p in paths)
            strict = any(reference_check(spec, p, True).valid for p in paths)
            row = expected.setdefault(line["n_obstacles"], [0, 0, 0])
            row[0] += 1
            row[1] += loose
            row[2] += strict
        got = {r["n_obstacles"]: [r["recheckable"], r["framework_semantics_successes"],
                                  r["exact_successes"]]
               for r in run_doc(run_id)["transcribed"]["per_obstacle"]}
        assert got == expected, run_id


@needs_reference
def test_importing_again_gives_the_committed_bytes(tmp_path):
    from click.testing import CliRunner

    from benchmark.cli import cli

    result = CliRunner().invoke(cli, ["import-paper-runs", "--runs", str(FULL),
                                      "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for run_id in (GEMINI, CLAUDE):
        mine = {p.relative_to(TRANSCRIBED / run_id): p.read_bytes()
                for p in (TRANSCRIBED / run_id).rglob("*") if p.is_file()}
        again = {p.relative_to(tmp_path / run_id): p.read_bytes()
                 for p in (tmp_path / run_id).rglob("*") if p.is_file()}
        assert mine.keys() == again.keys() and all(mine[k] == again[k] for k in mine), run_id
