"""What the benchmark scripts share: which checkout they measure, how busy the machine was, and
how a target is reported.

A target is reported "met" or with its measured shortfall only when the machine was quiet
while it was measured: the other processes' CPU use during the measurement (all CPU time the
kernel counted in /proc/stat, less this process's and its waited-for children's, over the wall
time: in cores, like a load average) below QUIET_LOAD. The 1-minute load average cannot serve:
a benchmark that has been busy for a minute raises it to about 1 by itself. On a busy machine
(these machines are small and shared) the figure is still printed, but the verdict is "not
measured (others' load L)". Nothing here asserts: a benchmark prints, a reader judges. Where
/proc/stat is missing, the 1-minute load average before the measurement is used instead.

`--root DIR` makes a script measure another checkout of hintbench (a worktree of an older
commit, say) with the same workload and the same code of the script itself, so before/after
figures come from one script on one machine:

    git worktree add /tmp/before <commit>
    python tools/bench_replay.py --root /tmp/before

Before anything is timed, the measured checkout's `benchmark/` is byte-compiled (its
`__pycache__`, which git ignores), as a user's first run leaves it. Without that, a machine
that sets PYTHONDONTWRITEBYTECODE (these do) or a fresh worktree makes every fresh process
the benchmarks start compile the package's sources again: 40-80 ms a process measured on
2026-12-15, which a user pays once, not on every command.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    compile_sources(root)
    sys.path.insert(0, str(root))
    return root


def compile_sources(root: Path) -> None:
    """Byte-compile `root`'s package where its bytecode is missing or stale (see above)."""
    import compileall

    if not compileall.compile_dir(str(root / "benchmark"), quiet=1):
        raise SystemExit(f"{root}: the package's sources do not compile")


def load() -> float:
    """The 1-minute load average (0.0 where the platform has none)."""
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):
        return 0.0


def _busy_seconds() -> float | None:
    """CPU seconds the kernel has counted as busy on all CPUs since boot, or None."""
    try:
        fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()
    except OSError:
        return None
    # cpu user nice system idle iowait irq softirq steal ...: all but idle and iowait.
    ticks = [int(v) for v in fields[1:9]]
    busy = ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6] + ticks[7]
    return busy / os.sysconf("SC_CLK_TCK")


def _own_seconds() -> float:
    import resource

    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


class OthersLoad:
    """`with OthersLoad() as q: ...`: q.value is the other processes' CPU use during the block,
    in cores (see the module docstring); the load average before it where /proc/stat is absent.
    Children must have been waited for (subprocess.run, a shut-down pool) to count as ours."""

    def __init__(self) -> None:
        self.value = 0.0

    def __enter__(self) -> OthersLoad:
        import time

        self._busy, self._own, self._t = _busy_seconds(), _own_seconds(), time.perf_counter()
        self._load = load()
        return self

    def __exit__(self, *exc: object) -> None:
        import time

        wall = time.perf_counter() - self._t
        busy = _busy_seconds()
        if self._busy is None or busy is None or wall <= 0:
            self.value = self._load
            return
        # Tick granularity (10 ms per CPU) makes short blocks noisy: never below zero.
        others = (busy - self._busy) - (_own_seconds() - self._own)
        self.value = max(0.0, others / wall)


@dataclass
class Target:
    name: str
    measured: float
    limit: float
    unit: str
    higher_is_better: bool = False
    others_load: float = 0.0

    @property
    def ok(self) -> bool:
        return self.measured >= self.limit if self.higher_is_better else self.measured <= self.limit

    def verdict(self) -> str:
        if self.others_load >= QUIET_LOAD:
            return f"not measured (others' load {self.others_load:.2f})"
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
                "others_load": self.others_load, "verdict": self.verdict()}


def _num(x: float) -> str:
    if x >= 100:
        return f"{x:,.0f}"
    if x >= 10:
        return f"{x:.1f}"
    return f"{x:.3g}"


def print_targets(targets: list[Target], title: str = "targets") -> None:
    print(f"\n{title} (a verdict needs the other processes' load below {QUIET_LOAD} while it "
          "was measured):")
    for t in targets:
        print("  " + t.line())


def _spin(n: int) -> None:
    """A fixed amount of interpreter work like a replay's or a check's: JSON decoded into
    small objects, Fractions, and the integer loops of the predicates (a loop of integer
    arithmetic alone hides what two processes share: caches and memory bandwidth)."""
    import json
    from fractions import Fraction

    doc = json.dumps([{"x": i, "y": [i, 2 * i, str(i)], "t": {"p": f"{i}/7"}}
                      for i in range(200)])
    total = Fraction(0)
    for k in range(n):
        rows = json.loads(doc)
        for row in rows[:20]:
            total += Fraction(row["x"], 7 + k % 5)
        acc = 0
        for i in range(300):
            acc += i * i % 7
    assert total >= 0 and acc >= 0


def _timed_spin(n: int, ready: object, go: object, out: object) -> None:
    """In a child: say ready, wait for the start signal, put the work's wall time on `out`."""
    import time

    _spin(max(1, n // 20))  # warm
    ready.put(None)  # type: ignore[attr-defined]
    go.wait()  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    _spin(n)
    out.put(time.perf_counter() - t0)  # type: ignore[attr-defined]


def slowest_in(processes: int, timed: Callable[..., None], args: tuple[Any, ...]) -> float:
    """The slowest wall time of `processes` spawned children that each run
    `timed(*args, ready, go, out)` (warm up, say ready, wait for `go`, put the work's wall time
    on `out`), all started at the same moment. `timed` must be importable by name."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    ready, out, go = ctx.Queue(), ctx.Queue(), ctx.Event()
    kids = [ctx.Process(target=timed, args=(*args, ready, go, out)) for _ in range(processes)]
    for kid in kids:
        kid.start()
    for _ in kids:
        ready.get()
    go.set()
    times = [out.get() for _ in kids]
    for kid in kids:
        kid.join()
    return max(times)


def efficiency(timed: Callable[..., None], args: tuple[Any, ...], repeats: int) -> float:
    """How fast each of two processes doing `timed`'s work at once runs, as a fraction of one
    alone: alternating, the best of `repeats` each (the host's speed drifts)."""
    alone, pair = [], []
    for _ in range(repeats):
        alone.append(slowest_in(1, timed, args))
        pair.append(slowest_in(2, timed, args))
    return min(alone) / min(pair)


def parallel_efficiency(n: int = 800, repeats: int = 5) -> float:
    """How fast each of two busy processes runs, as a fraction of one process alone: the same
    work (`_spin`) timed in one process and in two at once (`efficiency`).

    1.0 is two independent cores. Below that the machine's two CPUs share one core's resources
    (hyper-threads of one core, or a host that throttles): no `--jobs 2` can then be more than
    2x this figure faster than `--jobs 1`, and its CPU time grows by 1/this figure. Printed
    beside the `--jobs` targets so that a shortfall can be read against what the machine
    allows."""
    return efficiency(_timed_spin, (n,), repeats)
