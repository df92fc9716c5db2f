"""Every limit on untrusted input, in one place: `record`, `replay`, `verify` and `check` share them.

A model's reply, a submitted run and a user's path can be anything, so each is read within
fixed bounds and refused, with a one-line reason, beyond them. The modules that enforce a limit
import it from here; `LIMITS` lists them in the order they fire for each kind of input, and
docs/record-replay.md prints that table (a test keeps the two equal).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction

# --- numbers (every coordinate a user or a model gives) ---------------------------------------
MAX_ABS_COORDINATE = Fraction(10**6)  # |x| <= 1e6
MAX_SIGNIFICANT_DIGITS = 20
MAX_DECIMAL_PLACES = 30  # any exact literal, so 1e-999999999 cannot stall the exact conversion
MAX_INTEGER_DIGITS = 30  # any exact literal: at most 30 digits before the point
MAX_LITERAL_CHARS = 200  # a longer number literal is refused before it is read at all

# --- paths --------------------------------------------------------------------------------
MAX_PATH_WAYPOINTS = 10_000  # `check`, `problems render`, transcripts
MAX_PATHS_LINE_BYTES = 1_000_000  # one line of `check --paths-file` (about 35x that in memory)
MAX_Z3_PAIRS = 20_000  # segments x obstacles the z3 engine takes (0.6 ms a pair: <= ~12 s)

# --- a model's reply ------------------------------------------------------------------------
MAX_BODY_BYTES = 2_000_000  # one HTTP response body: `record` stops reading beyond it
MAX_RESPONSE_CHARS = 100_000  # the reply text the parser reads
MAX_RESPONSE_WAYPOINTS = 200  # waypoints in a parsed `new_path`

# --- a recorded run (cassettes/<run-id>/) -----------------------------------------------------
# A run id, as `record --run-id` takes it and as replay, verify and check-submission require of
# a run folder's name: it becomes a path and a URL, so nothing but these characters.
RUN_ID = re.compile(r"^[a-z0-9][a-z0-9._-]{0,99}$")
MAX_FILE_BYTES = 5_000_000  # any single file, as stored
MAX_DECOMPRESSED_BYTES = 20_000_000  # any gzip file, decompressed
MAX_RUN_BYTES = 50_000_000  # the whole run folder, as stored
MAX_DECOMPRESSED_RUN_BYTES = 200_000_000  # the whole run, every gzip file decompressed
MAX_EXCHANGES_PER_CASSETTE = 1_000  # far above any cap (1 + max_feedback <= 101)
MAX_IMAGE_SIDE = 2_048  # pixels, checked in the PNG header before any image is decoded
MAX_PROBLEM_BYTES = 5_000_000  # a problem file
MAX_JSON_DEPTH = 100  # containers nested in one JSON document (hintbench writes at most ~10)


@dataclass(frozen=True)
class Limit:
    input: str  # what is limited
    name: str  # the constant above
    value: str  # as the table shows it
    where: str  # who enforces it, and when


def _n(value: int) -> str:
    return f"{value:,}"


# In the order each input meets them: the first row of an input that is exceeded is the
# refusal its user sees.
LIMITS: tuple[Limit, ...] = (
    Limit("a model's reply", "MAX_BODY_BYTES", f"{_n(MAX_BODY_BYTES)} bytes",
          "record: while the body is read, before vcrpy stores it or the SDK parses it; the "
          "episode ends `error` (a synthetic `oversize` exchange keeps that for replay)"),
    Limit("a model's reply", "MAX_RESPONSE_CHARS", f"{_n(MAX_RESPONSE_CHARS)} characters",
          "the parser, on every proposal (record, run, replay): a format error"),
    Limit("a model's reply", "MAX_RESPONSE_WAYPOINTS", _n(MAX_RESPONSE_WAYPOINTS),
          "the parser: a format error"),
    Limit("a model's reply", "numbers", "as for a user's path",
          "the parser: a format error"),
    Limit("a recorded run", "MAX_FILE_BYTES", f"{_n(MAX_FILE_BYTES)} bytes",
          "verify, first (file sizes as stored, before anything is read); record warns at seal"),
    Limit("a recorded run", "MAX_RUN_BYTES", f"{_n(MAX_RUN_BYTES)} bytes",
          "verify, with the file sizes; record refuses to seal beyond it"),
    Limit("a recorded run", "MAX_DECOMPRESSED_BYTES", f"{_n(MAX_DECOMPRESSED_BYTES)} bytes",
          "verify and replay, per gzip file, while decompressing"),
    Limit("a recorded run", "MAX_DECOMPRESSED_RUN_BYTES", f"{_n(MAX_DECOMPRESSED_RUN_BYTES)} bytes",
          "verify's secret scan, over the whole run"),
    Limit("a recorded run", "MAX_EXCHANGES_PER_CASSETTE", _n(MAX_EXCHANGES_PER_CASSETTE),
          "verify and replay, per cassette (then: at most the episode's cap)"),
    Limit("a recorded run", "MAX_BODY_BYTES", f"{_n(MAX_BODY_BYTES)} bytes",
          "verify, per stored response body"),
    Limit("a recorded run", "MAX_IMAGE_SIDE", f"{_n(MAX_IMAGE_SIDE)} pixels",
          "verify, from each PNG's header, before it is decoded"),
    Limit("a recorded run", "MAX_PROBLEM_BYTES", f"{_n(MAX_PROBLEM_BYTES)} bytes",
          "verify and replay, per stored problem file"),
    Limit("a recorded run", "MAX_JSON_DEPTH", f"{MAX_JSON_DEPTH} levels",
          "verify, replay, check-submission and the site, as each JSON document of a run "
          "(run.json, files.json, a cassette, an exchange, a transcript) is parsed"),
    Limit("a user's path", "MAX_PATHS_LINE_BYTES", f"{_n(MAX_PATHS_LINE_BYTES)} bytes",
          "check --paths-file, per line, before it is parsed (the line gets an error line)"),
    Limit("a user's path", "MAX_LITERAL_CHARS", f"{_n(MAX_LITERAL_CHARS)} characters",
          "any number literal, before it is read"),
    Limit("a user's path", "MAX_INTEGER_DIGITS", f"{MAX_INTEGER_DIGITS} digits",
          "any number literal, before the point"),
    Limit("a user's path", "MAX_DECIMAL_PLACES", f"{MAX_DECIMAL_PLACES} places",
          "any number literal, after the point"),
    Limit("a user's path", "MAX_PATH_WAYPOINTS", _n(MAX_PATH_WAYPOINTS),
          "check, problems render"),
    Limit("a user's path", "MAX_ABS_COORDINATE", "|x| <= 1,000,000", "each coordinate"),
    Limit("a user's path", "MAX_SIGNIFICANT_DIGITS", f"{MAX_SIGNIFICANT_DIGITS} digits",
          "each coordinate"),
    Limit("a user's path", "MAX_Z3_PAIRS", f"{_n(MAX_Z3_PAIRS)} segment-obstacle pairs",
          "the z3 engine only (the exact engine takes any path within the limits above)"),
)


def limits_table() -> str:
    """The Markdown table docs/record-replay.md shows."""
    rows = ["| input | limit | value | enforced by, and when |", "|---|---|---|---|"]
    rows += [f"| {x.input} | `{x.name}` | {x.value} | {x.where} |" for x in LIMITS]
    return "\n".join(rows) + "\n"
