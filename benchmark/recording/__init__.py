"""Recording runs as cassettes and replaying them offline: the shell around the pure loop.

One room per job, each importing only the rooms below it:

    record.py    `hintbench record`: the loop against a live server, then prune and seal
    replay.py    `hintbench replay`: the loop against the cassettes, and the claims check
    versions.py  refusing a replay where an installed package could change a request
    episode.py   one episode inside a worker (recorded or replayed), and what it is sent
    naming.py    the model id a recording sends
    pools.py     the worker processes: pools, the fork server, the parent watch, --max-calls

`verify` (benchmark/verify.py) sits above replay; sealing, the cassettes and the run's episode
list (benchmark/runs/episodes.py) sit below all of them. docs/record-replay.md, "Where the code
lives", says which room holds what.

In hintbench 0.1.0 the names below were all in one module, `benchmark.recording`; they stay
importable from here for one release, until 0.2 (CHANGELOG.md). Each is looked up on first
use (PEP 562), so that importing one room, such as the worker pools, does not import every
other room with it.
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> the module that now holds it
_MOVED = {
    "RUN_ID": "benchmark.limits",
    "ReplayMismatch": "benchmark.errors",
    "Job": "benchmark.runs.episodes",
    "run_jobs": "benchmark.runs.episodes",
    "provider_model": "benchmark.recording.naming",
    "MaxCallsReached": "benchmark.recording.pools",
    "EPISODE_MODULES": "benchmark.recording.pools",
    "run_providers": "benchmark.recording.pools",
    "worker_pool": "benchmark.recording.pools",
    "process_pool": "benchmark.recording.pools",
    "forking_pool": "benchmark.recording.pools",
    "two_at_a_time": "benchmark.recording.pools",
    "cancel_queued_episodes": "benchmark.recording.pools",
    "estimate": "benchmark.recording.record",
    "record_run": "benchmark.recording.record",
    "seal_recording": "benchmark.recording.record",
    "check_versions": "benchmark.recording.versions",
    "unfinished_note": "benchmark.recording.replay",
    "replay_run": "benchmark.recording.replay",
    "check_claims": "benchmark.recording.replay",
}

__all__ = sorted(_MOVED)


def __getattr__(name: str) -> Any:
    if name in _MOVED:
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module 'benchmark.recording' has no attribute {name!r}")
