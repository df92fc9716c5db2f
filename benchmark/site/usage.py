"""Whether a run's token counts were measured or made up (issue 30 item 13).

A baseline has no tokenizer: `serve-baseline` answers every request with usage computed as
ceil(characters / 4) of the prompt and the reply (`benchmark.providers.serve.wire.tokens`), so
its counts are synthetic, comparable with nothing a real provider reports. The site marks them
wherever it shows them: the run page, and a `tokens_synthetic` field in leaderboard.json and
leaderboard.csv.
"""

from __future__ import annotations

from benchmark.site.runinfo import SiteRun

__all__ = ["SYNTHETIC_NOTE", "tokens_are_synthetic", "tokens_note"]

SYNTHETIC_NOTE = ("synthetic: a baseline has no tokenizer, so serve-baseline counts "
                  "ceil(characters / 4)")


def tokens_are_synthetic(run: SiteRun) -> bool:
    """True for a reference baseline or any model served by serve-baseline (an alias of a
    baseline included): their usage is ceil(characters / 4), never a tokenizer's count."""
    return run.is_reference or run.served_by.startswith(("serve-baseline", "baseline"))


def tokens_note(run: SiteRun) -> str:
    """The caveat shown beside the run's token count, or "" for measured counts."""
    return SYNTHETIC_NOTE if tokens_are_synthetic(run) else ""
