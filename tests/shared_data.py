"""Where the tests find the reference data of `../shared/` (never needed at run time).

`../shared/` sits beside the checkout in the project's workspace, not in a user's clone, so every
test that reads it skips cleanly when it is absent. `HINTBENCH_SHARED` points at another copy
of the whole folder, `HINTBENCH_REFERENCE` at another copy of `reference/` alone.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("HINTBENCH_SHARED") or ROOT.parent / "shared")
REFERENCE = Path(os.environ.get("HINTBENCH_REFERENCE") or SHARED / "reference")
PAPER_TEX = SHARED / "paper" / "paper.tex"


def skip_reason(path: Path) -> str:
    return (f"{path} is not here (the reference data lives in ../shared/ beside the checkout; "
            "set HINTBENCH_SHARED or HINTBENCH_REFERENCE to point elsewhere)")
