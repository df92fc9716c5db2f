"""The runs the site tests build a site from (tests/test_site.py, tests/test_site_browser.py).

* local run directories of the in-process baselines (reference rows, status local), one with a
  model reply holding markup and control characters, one marked fine-tuned;
* recorded runs through the real SDK and serve-baseline: a baseline under its own id (a
  reference row), two "models" that are baselines under other names (serve-baseline aliases)
  on the random suite's standard track, one more with custom settings (no workspace check,
  feedback cap 40), one asked for JSON answers, and the baseline itself on the standard track;
* a tampered copy of a recorded run, resealed, with a hand-written verification.json.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from benchmark.loop import run_episode
from benchmark.providers.baseline_server import BaselineServer
from benchmark.providers.registry import make_model
from benchmark.providers.retry import RetryPolicy
from benchmark.recording.record import record_run
from benchmark.runs.config import PRESETS, RunConfig
from benchmark.runs.rundir import execute_run
from benchmark.sealing import run_hash, seal_run


def unverified_copy(recorded: Path, into: Path) -> Path:
    """A copy of a recorded run under `into`/good with no verification.json, for a test to
    tamper with (the module's recording stays intact)."""
    copy = into / "good"
    shutil.copytree(recorded, copy)
    (copy / "verification.json").unlink(missing_ok=True)
    return copy


PROBLEMS = ("easy", "maze", "rand-k1-00", "rand-k3-07")
FAST = RetryPolicy(backoff_base_s=0.01, backoff_max_s=0.02, retry_after_cap_s=0.02, timeout_s=2)
EVIL = "<script>alert(1)</script> and <img src=x onerror=alert(2)>"
FT_REF = {"dataset": "ft-test", "sha256": "ab" * 32}


def _local_run(folder: Path, model: str, preset: str) -> Path:
    config = RunConfig(model=model, problems=PROBLEMS, trials=2, max_feedback=3,
                       hints=PRESETS[preset], preset=preset)
    agent = make_model(model)
    execute_run(config, folder, lambda p, t: run_episode(p, config, agent, t).transcript)
    return folder


ALIASES = {"acme-planner": "baseline-greedy", "zeta-planner": "baseline-oracle"}


def _record(tmp: Path, run_id: str, model: str, url: str, **kw: Any) -> Path:
    config = RunConfig(model=f"openai:{model}", suites=("random",), **kw)
    record_run(config, run_id=run_id, base_url=url, cassettes=tmp / "cassettes",
               out=tmp / "transcripts" / run_id, policy=FAST, jobs=2)
    return tmp / "cassettes" / run_id


def make_runs(tmp: Path) -> dict[str, Path]:
    """Every kind of run the site shows, built once per test session (see conftest.py)."""
    greedy = _local_run(tmp / "local" / "greedy-all", "baseline:greedy", "all")
    oracle = _local_run(tmp / "local" / "oracle-text", "baseline:oracle", "text")
    # A model's response with markup and control characters in it: shown as text, escaped.
    episode = greedy / "episodes" / "easy" / "trial-0.json"
    doc = json.loads(episode.read_text())
    doc["turns"][0]["response"] = EVIL + "\x00\x1b[31m\n" + doc["turns"][0]["response"]
    doc["turns"][0]["model_reported"] = "<script>alert(3)</script>"
    episode.write_text(json.dumps(doc, indent=2, sort_keys=True))
    # The same run again, marked fine-tuned: identical outcomes, and Table IV beside it.
    ft = tmp / "local" / "oracle-text-ft"
    shutil.copytree(oracle, ft)
    run_json = json.loads((ft / "run.json").read_text())
    run_json["config"]["fine_tuned_on"] = FT_REF
    (ft / "run.json").write_text(json.dumps(run_json, indent=2, sort_keys=True))
    # Recorded runs through the real SDK: a baseline under its own id (a reference row) and two
    # "models" that are baselines under other names (serve-baseline aliases): both on the
    # standard track of the random suite, and one more with custom settings.
    config = RunConfig(model="openai:baseline-greedy", problems=("easy", "rand-k1-00"),
                       trials=2, max_feedback=2, hints=PRESETS["all"], preset="all")
    with BaselineServer(aliases=ALIASES) as server:
        url = server.start()
        record_run(config, run_id="rec", base_url=url, cassettes=tmp / "cassettes",
                   out=tmp / "transcripts" / "rec", policy=FAST)
        acme = _record(tmp, "acme-standard", "acme-planner", url)
        zeta = _record(tmp, "zeta-standard", "zeta-planner", url)
        custom = _record(tmp, "acme-custom", "acme-planner", url, workspace_check=False,
                         max_feedback=40)
        greedy_random = _record(tmp, "baseline-greedy-random", "baseline-greedy", url)
        # The same "model" asked for JSON answers: its own track, compared with its text run.
        acme_json = _record(tmp, "acme-json", "acme-planner", url, answer_format="json")
    # A tampered copy: better results claimed, resealed, with a hand-written verification.json
    # whose run hash is right. No file in a run makes it verified.
    tampered = tmp / "tampered" / "acme-tampered"
    shutil.copytree(acme, tampered)
    run_json = json.loads((tampered / "run.json").read_text())
    run_json["recording"]["run_id"] = "acme-tampered"
    run_json["results"]["overall"]["successes"] = 100
    (tampered / "run.json").write_text(json.dumps(run_json, indent=2, sort_keys=True))
    seal_run(tampered)
    (tampered / "verification.json").write_text(json.dumps({"run_hash": run_hash(tampered)}))
    return {"greedy": greedy, "oracle": oracle, "ft": ft, "recorded": tmp / "cassettes" / "rec",
            "acme": acme, "zeta": zeta, "custom": custom, "greedy_random": greedy_random,
            "acme_json": acme_json,
            "tampered": tampered, "tmp": tmp}
