"""The episodes a run holds: every (problem, trial) its configuration makes, with its cap.

Shared by recording, replay, sealing and verify, which must all agree on exactly which
episodes a run has. A run's problems given as files are read back from the run folder
(`problems/<id>.json`), never from elsewhere.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmark.errors import BadInputError
from benchmark.problems.model import ID_PATTERN, Problem
from benchmark.runs.config import RunConfig
from benchmark.runs.rundir import select_problems


@dataclass(frozen=True)
class Job:
    problem_id: str
    trial: int



def run_problems(config: RunConfig, folder: Path, files: dict[str, str]) -> list[Problem]:
    """The run's problems, file problems read back from the run folder (never from elsewhere)."""
    refs = []
    for r in config.problems:
        if r in files:
            pid = files[r]
            if not isinstance(pid, str) or not ID_PATTERN.match(pid):
                raise BadInputError(f"{folder.name}: stored problem id {pid!r} is not valid")
            refs.append(str(folder / "problems" / f"{pid}.json"))
        elif r.endswith(".json"):
            raise BadInputError(f"{folder.name}: problem {r!r} is not stored in the run")
        else:
            refs.append(r)
    return select_problems(RunConfig.from_json({**config.to_json(), "problems": refs}))


def run_jobs(folder: Path, doc: dict[str, Any]) -> list[tuple[Job, int]]:
    """Every episode a recorded run must hold, with its cap (1 + max_feedback)."""
    config = RunConfig.from_json(doc["config"])
    problems = run_problems(config, folder, doc.get("recording", {}).get("problem_files", {}))
    return [(Job(p.id, t), 1 + config.max_feedback_for(p.suite))
            for p in problems for t in range(config.trials_for(p.suite))]

