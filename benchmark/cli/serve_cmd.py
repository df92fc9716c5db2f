"""`hintbench serve-baseline`: the baseline agents behind an OpenAI-compatible loopback server."""

from __future__ import annotations

import signal
import threading
from typing import Any

import click

from benchmark.errors import BadInputError


@click.command("serve-baseline")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to bind; a non-loopback one needs --allow-non-loopback.")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port to listen on; 0 picks a free one (printed on the first line).")
@click.option("--allow-non-loopback", is_flag=True,
              help="Allow binding a host other than 127.0.0.1 / ::1 / localhost.")
@click.option("--faults", "rate", type=click.FloatRange(0, 1), default=0.0, show_default=True,
              help="Probability that a chat request gets an injected fault.")
@click.option("--fault-seed", type=int, default=0, show_default=True,
              help="Seed of the fault sequence (one PRNG per server).")
@click.option("--fault-kinds", default="all", show_default=True,
              help="Comma list of fault kinds: 429, 500, slow, truncated, empty, 400 (all: every "
              "kind but 400, which is not retried).")
@click.option("--retry-after-cap", type=click.IntRange(0), default=1, show_default=True,
              help="Retry-After seconds sent with a 429 fault.")
@click.option("--slow-s", type=click.FloatRange(0), default=3.0, show_default=True,
              help="Seconds a `slow` fault waits before answering.")
@click.option("--max-faults", type=click.IntRange(0), default=None,
              help="Stop injecting faults after this many [default: never stop].")
@click.option("--vary-replies", is_flag=True,
              help="Append a counter and the clock to every reply, like a non-deterministic "
              "model (the paths stay the baselines').")
@click.option("--alias", "aliases", multiple=True, metavar="NAME=BASELINE",
              help="Answer model NAME as that baseline (e.g. acme-planner=baseline-greedy), "
              "reporting NAME as the model (repeatable).")
@click.option("--quiet", is_flag=True, help="Print only the base URL on the first line.")
@click.option("--verbose", is_flag=True, help="Log every request on stderr.")
def serve_baseline(host: str, port: int, allow_non_loopback: bool, rate: float, fault_seed: int,
                   fault_kinds: str, retry_after_cap: int, slow_s: float,
                   max_faults: int | None, vary_replies: bool, aliases: tuple[str, ...],
                   quiet: bool, verbose: bool) -> None:
    """Serve the baseline agents over the OpenAI chat-completions protocol, until SIGINT/SIGTERM.

    Models: baseline-straight, baseline-greedy, baseline-oracle, baseline-random (and
    ft:<base>:<org>:<baseline name>:<id>). Responses are deterministic, so recorded exchanges
    replay byte for byte. --faults injects 429, 500, slow, truncated or empty replies, from a
    seeded sequence, to exercise retry logic.

    \b
    Example:
      hintbench serve-baseline --port 8765 &
      hintbench serve-baseline --port 8766 --faults 0.3 --fault-seed 1 --fault-kinds 429,500 &
    """
    from benchmark.providers.baseline_server import MODEL_IDS, BaselineServer, FaultConfig

    if quiet and verbose:
        raise BadInputError("--quiet and --verbose cannot be combined")
    faults = FaultConfig(rate=rate, seed=fault_seed, kinds=FaultConfig.parse_kinds(fault_kinds),
                         retry_after_cap=retry_after_cap, slow_s=slow_s, max_faults=max_faults)
    pairs = [a.partition("=") for a in aliases]
    if any(not name or not sep or not target for name, sep, target in pairs):
        raise BadInputError("--alias takes NAME=BASELINE, e.g. acme-planner=baseline-greedy")
    server = BaselineServer(host, port, faults=faults, verbose=verbose,
                            allow_non_loopback=allow_non_loopback, vary_replies=vary_replies,
                            aliases={name: target for name, _, target in pairs})
    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        url = server.start()
        try:
            if quiet:
                click.echo(url)
            else:
                click.echo(f"serving OpenAI-compatible baselines on {url} "
                           f"(models: {', '.join(MODEL_IDS)}); Anthropic and Gemini clients use "
                           f"--base-url {server.root_url}", nl=True)
            while not stop.wait(0.5):
                pass
        finally:
            server.stop()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
