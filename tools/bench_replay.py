#!/usr/bin/env python3
"""Benchmark of verifying and replaying the shipped recorded runs (cassettes/).

    python tools/bench_replay.py [--root DIR] [--cassettes DIR] [--jobs 2] [--rounds 3] [--json]

`--root` measures another checkout (see tools/benchtargets.py) on the same runs: by default
this checkout's `cassettes/` and `transcribed/`. Every `hintbench verify` here gets a fresh,
empty verification cache, so nothing is reused.

Measured:
* `hintbench verify` of every replayable run with --jobs 1 and --jobs N (default 2), in
  `--rounds` alternating rounds (default 3; the order flips each round): wall time and CPU
  time (the command and its workers). The --jobs ratios are the medians of each round's
  paired ratio: one pair alone swung from 1.16x to 1.60x within minutes on 2026-12-15;
* what two CPUs allow: the small probe of benchtargets.parallel_efficiency, and the same with
  a replay as the work (`replay_efficiency`), which shares more of the machine, run at the
  start of each round, so that each round's ratios are read against its own bound;
* an in-process replay of each run (one worker), with a timer around the model call (the SDK
  plus vcrpy playback): per run its time and exchanges, from which a least-squares line gives
  the fixed cost of a run and the cost of an exchange (the slope: seconds per 1,000
  exchanges); the SDK + playback share per exchange, for the real model's runs (SmolLM2) apart
  from the baselines, whose ten identical trials flatter any cache, split into the playback
  (vcrpy's stub from live request to played response, with hintbench's filter and match) and
  the rest (the SDK and httpx2); and, timed directly, each
  run's work outside its episodes (the intercept mixes in what runs differ by per exchange);
* the transcribed runs' re-check (they are re-checked, not replayed), apart;
* repository size and bytes per exchange.

Targets: all shipped runs verified in <= 30 s with --jobs 2; --jobs 2 >= 1.6x faster than
--jobs 1 at <= 1.15x its CPU (printed beside what this machine's two CPUs allow: see
benchtargets.parallel_efficiency and replay_efficiency); per-run fixed cost <= 0.2 s;
SDK + playback <= 0.5 ms per exchange; the shipped runs <= 25 MB.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchtargets import (  # noqa: E402
    HERE,
    OthersLoad,
    Target,
    efficiency,
    parallel_efficiency,
    print_targets,
    use_root,
)

REAL_MODEL_PREFIX = "smollm2"


def replayable(cassettes: Path) -> list[Path]:
    out = []
    for d in sorted(p for p in cassettes.iterdir() if (p / "run.json").is_file()):
        doc = json.loads((d / "run.json").read_text())
        if doc.get("status") == "complete" and "recording" in doc:
            out.append(d)
    return out


def exchanges_of(folder: Path) -> int:
    import gzip

    return sum(len(json.loads(gzip.decompress(c.read_bytes()))["interactions"])
               for c in folder.glob("*/trial-*.json.gz"))


def timed_command(root: Path, args: list[str]) -> tuple[float, float, float]:
    """(wall s, CPU s of the command and its workers, others' load) of `hintbench ARGS`."""
    env = {**os.environ, "PYTHONPATH": str(root),
           "HINTBENCH_CACHE_DIR": tempfile.mkdtemp(prefix="bench-cache-")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    with OthersLoad() as quiet:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "benchmark", *args], cwd=root, env=env,
                              capture_output=True, text=True)
        wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout[-2000:] + proc.stderr[-2000:])
        raise SystemExit(f"hintbench {' '.join(args[:2])} failed under {root}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, quiet.value


def inner(folders: list[Path], transcribed: list[Path]) -> dict[str, object]:
    """In this process (the measured checkout imported): replay each run with a timer around
    the model call; re-check each transcribed run."""
    import vcr.stubs.httpx_stubs as stubs

    import benchmark.providers.openai_provider as oa
    import benchmark.recording.replay as replay_module
    from benchmark.recording.replay import replay_run

    spent = {"model": 0.0, "episodes": 0.0, "playback": 0.0}

    def timing(key: str, fn: Any) -> Any:
        """`fn`, adding its wall time to spent[key]."""
        def timed(*args, **kwargs):  # type: ignore[no-untyped-def]
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - t0
        return timed

    oa.OpenAIModel.complete = timing("model", oa.OpenAIModel.complete)  # type: ignore[method-assign]
    # Within the model call, vcrpy's stub from the live request to the played response
    # (its request conversion, hintbench's filter and match, the response it builds): the
    # playback's share. The rest is the SDK and httpx2 (and the provider's own few lines).
    stubs._vcr_request = timing("playback", stubs._vcr_request)
    # The episodes' share of a run, timed directly: what is left is the run's own fixed work
    # (reading and checking run.json, the claims, aggregation), free of the intercept's
    # confounding (runs differ in episodes per exchange and in hint cost per exchange).
    replay_module.run_in_workers = timing("episodes", replay_module.run_in_workers)
    replay_run(folders[0], out=None)  # warm: imports, SDK client, caches of the first run
    runs = []
    for folder in folders:
        spent["model"] = spent["episodes"] = spent["playback"] = 0.0
        t0 = time.perf_counter()
        replay_run(folder, out=None)
        total = time.perf_counter() - t0
        runs.append({"run": folder.name, "s": total, "model_s": spent["model"],
                     "playback_s": spent["playback"],
                     "outside_episodes_s": total - spent["episodes"],
                     "exchanges": exchanges_of(folder)})
    rechecks = []
    recheck_transcribed: Any
    try:
        from benchmark.site.collect import recheck_transcribed
    except ImportError:  # a checkout from before transcribed runs
        recheck_transcribed = None
    for folder in transcribed if recheck_transcribed is not None else []:
        doc = json.loads((folder / "run.json").read_text())
        t0 = time.perf_counter()
        failure = recheck_transcribed(folder, doc)
        rechecks.append({"run": folder.name, "s": time.perf_counter() - t0,
                         "ok": failure is None})
    return {"runs": runs, "rechecks": rechecks}


def _timed_replay(folder: str, ready: Any, go: Any, out: Any) -> None:
    """In a child: replay `folder` once to warm up, say ready, wait for the start signal, then
    put the wall time of a second replay on `out`."""
    from benchmark.recording.replay import replay_run

    replay_run(Path(folder), out=None)
    ready.put(None)
    go.wait()
    t0 = time.perf_counter()
    replay_run(Path(folder), out=None)
    out.put(time.perf_counter() - t0)


def replay_efficiency(folder: Path, repeats: int = 3) -> float:
    """benchtargets.parallel_efficiency with a replay of `folder` as the work: how fast each of
    two processes replaying at once runs, as a fraction of one alone (alternating, the best of
    `repeats` each). A replay touches far more memory than the small probe, so it feels what
    two CPUs share (caches, memory bandwidth, a host's other tenants) more: this, not the probe,
    bounds what `--jobs 2` can gain."""
    return efficiency(_timed_replay, (str(folder),), repeats)


def fit(points: list[tuple[float, float]]) -> tuple[float, float]:
    """Least squares y = a + b x: (a, b)."""
    n = len(points)
    mx = sum(x for x, _ in points) / n
    my = sum(y for _, y in points) / n
    sxx = sum((x - mx) ** 2 for x, _ in points)
    b = sum((x - mx) * (y - my) for x, y in points) / sxx if sxx else 0.0
    return my - b * mx, b


def main(argv: list[str]) -> int:
    root = use_root(argv)
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cassettes", type=Path, default=HERE / "cassettes")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=3,
                    help="alternating rounds of verify --jobs 1 and --jobs N (default 3)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.jobs < 2:
        ap.error("--rounds must be at least 1 and --jobs at least 2")
    folders = replayable(args.cassettes)
    transcribed_dir = args.cassettes.parent / "transcribed"
    transcribed = sorted(p for p in transcribed_dir.glob("*") if (p / "run.json").is_file()) \
        if transcribed_dir.is_dir() else []
    if args.inner:
        print(json.dumps(inner(folders, transcribed)))
        return 0

    sizes = {f.name: sum(p.stat().st_size for p in f.rglob("*") if p.is_file()) for f in folders}
    exchanges = {f.name: exchanges_of(f) for f in folders}
    total_ex = sum(exchanges.values())
    names = [str(f) for f in folders]
    with OthersLoad() as quiet_machine:
        machine = parallel_efficiency()
    probe_run = min(folders, key=lambda f: abs(exchanges[f.name] - 600))
    rounds, probes, probe_loads = [], [], []
    for k in range(args.rounds):  # alternating, the order flipped each round: the host drifts
        # Each round starts with its own replay probe (the best of two, alone and in pairs),
        # so that its ratios can be read against what the machine allowed a minute, not a
        # quarter of an hour, apart. The host's speed moves within seconds too: a probe can
        # read low, and a round can then pass 100% of it.
        with OthersLoad() as quiet_workload:
            probes.append(replay_efficiency(probe_run, repeats=2))
        probe_loads.append(quiet_workload.value)
        order = ("1", str(args.jobs)) if k % 2 == 0 else (str(args.jobs), "1")
        measured_round = {j: timed_command(root, ["verify", *names, "--jobs", j]) for j in order}
        rounds.append((measured_round["1"], measured_round[str(args.jobs)]))
    workload = statistics.median(probes)

    def medians(side: int) -> tuple[float, float, float]:
        """(median wall s, median CPU s, the largest others' load) of one side of the rounds."""
        return (statistics.median(r[side][0] for r in rounds),
                statistics.median(r[side][1] for r in rounds), max(r[side][2] for r in rounds))

    (wall1, cpu1, load1), (walln, cpun, loadn) = medians(0), medians(1)
    speedups = [one[0] / many[0] for one, many in rounds]
    cpu_ratios = [many[1] / one[1] for one, many in rounds]

    env = {**os.environ, "HINTBENCH_CACHE_DIR": tempfile.mkdtemp(prefix="bench-cache-")}
    with OthersLoad() as quiet:
        proc = subprocess.run([sys.executable, __file__, "--root", str(root), "--cassettes",
                               str(args.cassettes), "--inner"], capture_output=True, text=True,
                              env=env)
    load_inner = quiet.value
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-3000:])
        return 1
    measured = json.loads(proc.stdout.strip().splitlines()[-1])
    runs = measured["runs"]
    fixed, per_exchange = fit([(r["exchanges"], r["s"]) for r in runs])
    real = [r for r in runs if r["run"].startswith(REAL_MODEL_PREFIX)]
    base = [r for r in runs if not r["run"].startswith(REAL_MODEL_PREFIX)]

    def per_ex(rows: list[dict], key: str) -> float:  # type: ignore[type-arg]
        n = sum(r["exchanges"] for r in rows)
        return 1000 * sum(r[key] for r in rows) / n if n else 0.0

    figures = {
        "root": str(root), "runs": len(folders), "exchanges": total_ex,
        "bytes": sum(sizes.values()),
        "verify_jobs1": {"wall_s": wall1, "cpu_s": cpu1, "others_load": load1},
        f"verify_jobs{args.jobs}": {"wall_s": walln, "cpu_s": cpun, "others_load": loadn},
        "verify_rounds": [{"jobs1": list(one), f"jobs{args.jobs}": list(many)}
                          for one, many in rounds],
        "speedup_median": statistics.median(speedups),
        "cpu_ratio_median": statistics.median(cpu_ratios),
        "replay_parallel_efficiency": workload,
        "replay_parallel_efficiency_per_round": probes,
        "replay_parallel_efficiency_others_load": max(probe_loads),
        "per_run": runs, "fixed_s_per_run": fixed,
        "outside_episodes_s_median": statistics.median(r["outside_episodes_s"] for r in runs),
        "s_per_1000_exchanges": 1000 * per_exchange,
        "sdk_playback_ms_per_exchange": {"real_model": per_ex(real, "model_s"),
                                         "baselines": per_ex(base, "model_s")},
        "total_ms_per_exchange": {"real_model": per_ex(real, "s"), "baselines": per_ex(base, "s")},
        "playback_ms_per_exchange": {"real_model": per_ex(real, "playback_s"),
                                     "baselines": per_ex(base, "playback_s")},
        "transcribed_rechecks": measured["rechecks"],
        "machine_parallel_efficiency": machine,
        "machine_parallel_efficiency_others_load": quiet_machine.value,
    }
    targets = [
        Target(f"verify all {len(folders)} runs, --jobs {args.jobs} (wall)", walln, 30.0, "s",
               others_load=loadn),
        Target(f"--jobs {args.jobs} speed-up over --jobs 1 (wall, median of rounds)",
               statistics.median(speedups), 1.6, "x", higher_is_better=True,
               others_load=max(load1, loadn)),
        Target(f"--jobs {args.jobs} CPU over --jobs 1 CPU (median of rounds)",
               statistics.median(cpu_ratios), 1.15, "x", others_load=max(load1, loadn)),
        Target("fixed cost of a run (least-squares intercept)", fixed, 0.2, "s",
               others_load=load_inner),
        Target("SDK + playback per exchange, all runs", per_ex(runs, "model_s"), 0.5, "ms",
               others_load=load_inner),
        Target("shipped runs' size", sum(sizes.values()) / 1e6, 25.0, "MB"),
    ]
    figures["targets"] = [t.to_json() for t in targets]
    if args.json:
        print(json.dumps(figures, indent=1, sort_keys=True))
        return 0
    print(f"measuring {root}: {len(folders)} replayable runs, {total_ex:,} exchanges, "
          f"{sum(sizes.values()) / 1e6:.2f} MB")
    print(f"\n{'run':44} {'exchanges':>9} {'replay s':>9} {'SDK+vcr ms/ex':>14} {'ms/ex':>7}")
    for r in runs:
        print(f"{r['run']:44} {r['exchanges']:9,} {r['s']:9.2f} "
              f"{1000 * r['model_s'] / max(1, r['exchanges']):14.2f} "
              f"{1000 * r['s'] / max(1, r['exchanges']):7.2f}")
    print()
    for k, ((one, many), probe) in enumerate(zip(rounds, probes, strict=True), 1):
        print(f"round {k}: verify --jobs 1 {one[0]:.1f} s wall, {one[1]:.1f} s CPU; --jobs "
              f"{args.jobs} {many[0]:.1f} s wall, {many[1]:.1f} s CPU: {one[0] / many[0]:.2f}x "
              f"faster at {many[1] / one[1]:.2f}x the CPU (others' load {one[2]:.2f}, "
              f"{many[2]:.2f}); replay probe {probe:.0%}")
    print(f"medians: verify --jobs 1 {wall1:.1f} s wall, {cpu1:.1f} s CPU; --jobs {args.jobs} "
          f"{walln:.1f} s wall, {cpun:.1f} s CPU")
    print(f"this machine: two busy processes each run at {machine:.0%} of one alone, so two "
          f"workers can be at most {2 * machine:.2f}x faster than one, at >= {1 / machine:.2f}x "
          f"its CPU (others' load {quiet_machine.value:.2f})")
    print(f"  with a replay as the work (each round's probe; median): {workload:.0%} of one "
          f"alone, so at most {2 * workload:.2f}x faster, at >= {1 / workload:.2f}x the CPU "
          f"(others' load {max(probe_loads):.2f})")
    if args.jobs == 2:  # the probes run two processes
        reached = [(one[0] / many[0]) / (2 * probe)
                   for (one, many), probe in zip(rounds, probes, strict=True)]
        over = [(many[1] / one[1]) * probe
                for (one, many), probe in zip(rounds, probes, strict=True)]
        print(f"  so --jobs 2 reached {', '.join(f'{r:.0%}' for r in reached)} of the speed-up "
              f"its round's probe allowed (median {statistics.median(reached):.0%}), at "
              f"{', '.join(f'{o:.2f}x' for o in over)} that CPU (median "
              f"{statistics.median(over):.2f}x)")
    print(f"replay cost: {fixed:.3f} s per run + {1000 * per_exchange:.2f} s per 1,000 exchanges "
          f"(one worker, in process)")
    outside = sorted(r["outside_episodes_s"] for r in runs)
    print(f"  a run's own work outside its episodes, timed directly: median "
          f"{statistics.median(outside):.3f} s, largest {outside[-1]:.3f} s")
    for label, key in (("SmolLM2 (real model)", "real_model"), ("baselines", "baselines")):
        print(f"  {label:22} SDK + playback "
              f"{figures['sdk_playback_ms_per_exchange'][key]:.2f} ms/exchange (of which "
              f"playback {figures['playback_ms_per_exchange'][key]:.2f}), everything "
              f"{figures['total_ms_per_exchange'][key]:.2f} ms/exchange")
    print(f"  all runs: the SDK and httpx2 alone {per_ex(runs, 'model_s') - per_ex(runs, 'playback_s'):.2f} "
          f"ms/exchange; vcrpy's stub with hintbench's filter and match "
          f"{per_ex(runs, 'playback_s'):.2f} ms/exchange")
    for r in measured["rechecks"]:
        print(f"transcribed {r['run']}: re-checked in {r['s']:.2f} s "
              f"({'passes' if r['ok'] else 'FAILS'})")
    print_targets(targets)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
