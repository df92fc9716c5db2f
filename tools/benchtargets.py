"""What the benchmark scripts share: which checkout they measure, the load average, and how a
target is reported.

A target is reported "met" or with its measured shortfall only when the machine was quiet
before the measurement (1-minute load average below QUIET_LOAD); on a busy machine (these
machines are small and shared) the figure is still printed, but the verdict is "not measured
(load L)". Nothing here asserts: a benchmark prints, a reader judges.

`--root DIR` makes a script measure another checkout of hintbench (a worktree of an older
commit, say) with the same workload and the same code of the script itself, so before/after
figures come from one script on one machine:

    git worktree add /tmp/before <commit>
    python tools/bench_replay.py --root /tmp/before
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
QUIET_LOAD = 0.5


def use_root(argv: list[str]) -> Path:
    """The checkout to measure (`--root DIR`, removed from argv; default this one), put first
    on sys.path so `import benchmark` imports it."""
    root = HERE
    if "--root" in argv:
        i = argv.index("--root")
        root = Path(argv[i + 1]).resolve()
        del argv[i:i + 2]
    if not (root / "benchmark" / "__init__.py").is_file():
        raise SystemExit(f"--root {root}: not a hintbench checkout (no benchmark/__init__.py)")
    sys.path.insert(0, str(root))
    return root


def load() -> float:
    """The 1-minute load average (0.0 where the platform has none)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return 0.0


@dataclass
class Target:
    name: str
    measured: float
    limit: float
    unit: str
    higher_is_better: bool = False
    load_before: float = 0.0

    @property
    def ok(self) -> bool:
        return self.measured >= self.limit if self.higher_is_better else self.measured <= self.limit

    def verdict(self) -> str:
        if self.load_before >= QUIET_LOAD:
            return f"not measured (load {self.load_before:.2f})"
        if self.ok:
            return "met"
        if self.higher_is_better:
            return f"shortfall: {self.limit / self.measured:.2f}x below" if self.measured else \
                "shortfall"
        return f"shortfall: {self.measured / self.limit:.2f}x over"

    def line(self) -> str:
        sign = ">=" if self.higher_is_better else "<="
        return (f"{self.name:<58} {_num(self.measured):>10} {self.unit:<9} "
                f"(target {sign} {_num(self.limit)}): {self.verdict()}")

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "measured": self.measured, "limit": self.limit,
                "unit": self.unit, "higher_is_better": self.higher_is_better,
                "load_before": self.load_before, "verdict": self.verdict()}


def _num(x: float) -> str:
    if x >= 100:
        return f"{x:,.0f}"
    if x >= 10:
        return f"{x:.1f}"
    return f"{x:.3g}"


def print_targets(targets: list[Target], title: str = "targets") -> None:
    print(f"\n{title} (a verdict needs a 1-minute load below {QUIET_LOAD} before the run):")
    for t in targets:
        print("  " + t.line())
