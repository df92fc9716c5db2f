"""Run metrics: the paper's S%, N and PL, plus the statistics a reader needs to trust them.

Everything here is computed from *episode summaries*, the plain dicts a run stores in its
`run.json` (one per problem x trial). The keys this module reads:

    problem        problem id
    suite          "handcrafted" | "random" | "paper-random" | any other name
    n_obstacles    int
    outcome        "success" | "failure" | "error"
    cap            the most proposals the episode could make (1 + max_feedback)
    n_proposals    proposals made (error episodes included)
    N              proposal index of the success, 1 = first try (success only)
    PL             segments of the successful path (success only)
    waypoints      waypoints of the successful path (success only)
    length_ratio   path length / the oracle's shortest length (success only; may be null)
    format_errors  proposals that failed to parse
    last_failure   reasons of the last proposal of a failed episode, among
                   "start", "goal", "collision", "workspace", "format"
    tokens         {"prompt": int, "completion": int} or null

`trial`, `path_length` are carried by the summaries but not needed here.

Conventions (the paper's, made explicit):

* An *error* episode (the provider failed, a quota ran out...) is not an attempt of the LLM:
  it is excluded from `n`, from S% and from every mean, and its count is reported beside them
  (`errors`). Its proposals, format errors and tokens still count (they were spent).
* N, PL, waypoints and length ratio are averaged over the successful episodes only; PL is the
  paper's "path length" in segments, `mean_waypoints` is the same path counted in waypoints
  (= PL + 1), the unit the paper's framework printed.
* `success_at_k[k-1]` is the fraction of the `n` episodes solved within k proposals, for
  k = 1..cap. `cap` is the `cap` argument of `aggregate`, or else the largest episode `cap` in
  the group. A group normally has one cap (a suite has one `max_feedback`); a group only mixes
  caps when a user pools runs of different settings, and then an episode with a smaller cap
  simply stays flat after its own cap. With the cap of every episode equal to the group's,
  `success_at_k[-1] == success_rate`.

All numbers are computed exactly (fractions) and rounded once, to 6 decimals, so an aggregate
does not depend on the order of its episodes and is byte-for-byte stable as JSON.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction
from typing import Any

from benchmark.errors import BadInputError

__all__ = [
    "HANDCRAFTED_ORDER",
    "FAILURE_REASONS",
    "OUTCOMES",
    "wilson_interval",
    "group_key",
    "group_order",
    "aggregate",
    "stats",
]

# The handcrafted problems in the order of the paper's tables.
HANDCRAFTED_ORDER = (
    "box-boundary",
    "easy",
    "wall",
    "box",
    "canyon",
    "diagonal-wall",
    "curve",
    "spiral",
    "maze",
    "scots",
)
# Obstacle-count suites: grouped by obstacle count, listed in this order after the handcrafted.
COUNT_SUITES = ("random", "paper-random", "random-r")
FAILURE_REASONS = ("start", "goal", "collision", "workspace", "format")
OUTCOMES = ("success", "failure", "error")

_Z95 = 1.959963984540054  # the 0.975 quantile of the standard normal distribution
_DIGITS = 6
_COUNT_KEY = re.compile(r"^(?P<suite>[^:]+):(?P<k>\d+) Obs$")


# --------------------------------------------------------------------------- Wilson interval


def wilson_interval(successes: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95% with the default `z`).

        centre = (p + z^2 / 2n) / (1 + z^2 / n)
        half   = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / 4n^2)

    `n == 0` gives the uninformative (0.0, 1.0). The bounds are clamped to [0, 1]; 0 successes
    give a lower bound of exactly 0.0 and n successes an upper bound of exactly 1.0.
    """
    for name, value in (("successes", successes), ("n", n)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"wilson_interval: {name} must be an int, got {value!r}")
    if n < 0 or not 0 <= successes <= max(n, 0):
        raise ValueError(f"wilson_interval: need 0 <= successes <= n, got {successes}/{n}")
    if not (isinstance(z, int | float) and math.isfinite(z) and z > 0):
        raise ValueError(f"wilson_interval: z must be a positive finite number, got {z!r}")
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1.0 - p) / n + z2 / (4 * n * n))
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return (lo, hi)


# --------------------------------------------------------------------------- grouping


def group_key(summary: Mapping[str, Any]) -> str:
    """The table row an episode belongs to.

    Handcrafted episodes group by problem id; `random` and `paper-random` episodes by obstacle
    count, as "<suite>:<k> Obs" (e.g. "random:3 Obs"); any other suite by problem id.
    """
    suite = summary.get("suite")
    if suite in COUNT_SUITES:
        k = summary.get("n_obstacles")
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise BadInputError(
                f"episode of {summary.get('problem')!r} ({suite}): n_obstacles must be a "
                f"non-negative int, got {k!r}"
            )
        return f"{suite}:{k} Obs"
    problem = summary.get("problem")
    if not isinstance(problem, str) or not problem:
        raise BadInputError(f"episode summary without a problem id: {dict(summary)!r}")
    return problem


def _order_key(key: str) -> tuple[int, int, str]:
    if key in HANDCRAFTED_ORDER:
        return (0, HANDCRAFTED_ORDER.index(key), "")
    if key.endswith("-disc") and key[:-5] in HANDCRAFTED_ORDER:  # handcrafted-r, after them
        return (0, len(HANDCRAFTED_ORDER) + HANDCRAFTED_ORDER.index(key[:-5]), "")
    m = _COUNT_KEY.match(key)
    if m and m["suite"] in COUNT_SUITES:
        return (1 + COUNT_SUITES.index(m["suite"]), int(m["k"]), "")
    return (1 + len(COUNT_SUITES), 0, key)


def group_order(keys: Iterable[str]) -> list[str]:
    """Group keys in table order: the 10 handcrafted problems in the paper's order, then
    "random:1 Obs", "random:2 Obs"... (numerically), then "paper-random:<k> Obs" likewise,
    then anything else sorted by name. Duplicates are dropped."""
    return sorted(set(keys), key=_order_key)


def _suite_order(suites: Iterable[str]) -> list[str]:
    fixed = ("handcrafted", *COUNT_SUITES[:2], "handcrafted-r", *COUNT_SUITES[2:])
    return sorted(set(suites), key=lambda s: (fixed.index(s), "") if s in fixed
                  else (len(fixed), s))


# --------------------------------------------------------------------------- validation


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _where(s: Mapping[str, Any]) -> str:
    return f"episode {s.get('problem')!r} trial {s.get('trial')!r}"


def _int_field(s: Mapping[str, Any], name: str, *, minimum: int = 0, required: bool) -> int | None:
    value = s.get(name)
    if value is None:
        if required:
            raise BadInputError(f"{_where(s)}: {name!r} is missing; the run file is damaged")
        return None
    if not _is_int(value) or value < minimum:
        raise BadInputError(f"{_where(s)}: {name!r} must be an int >= {minimum}, got {value!r}")
    return value


def _ratio(s: Mapping[str, Any]) -> Fraction | None:
    value = s.get("length_ratio")
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise BadInputError(f"{_where(s)}: length_ratio must be a finite number, got {value!r}")
    return Fraction(value)


def _tokens(s: Mapping[str, Any]) -> tuple[int, int] | None:
    value = s.get("tokens")
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise BadInputError(f"{_where(s)}: tokens must be an object or null, got {value!r}")
    counts = []
    for part in ("prompt", "completion"):
        c = value.get(part, 0)
        if c is None:
            c = 0
        if not _is_int(c) or c < 0:
            raise BadInputError(f"{_where(s)}: tokens.{part} must be an int >= 0, got {c!r}")
        counts.append(c)
    return counts[0], counts[1]


# --------------------------------------------------------------------------- statistics


def _num(x: Fraction | int | float | None) -> float | None:
    """Round once, exactly (half to even on the exact value), to 6 decimals."""
    if x is None:
        return None
    return float(round(Fraction(x), _DIGITS))


def _mean(values: Sequence[Fraction | int]) -> float | None:
    if not values:
        return None
    return _num(sum((Fraction(v) for v in values), Fraction(0)) / len(values))


def stats(summaries: Iterable[Mapping[str, Any]], cap: int | None = None) -> dict[str, Any]:
    """The Stats of one pool of episodes (see `aggregate` for the schema)."""
    episodes = list(summaries)
    n = errors = successes = proposals = format_errors = 0
    reporting = prompt_tokens = completion_tokens = 0
    n_values: list[int] = []
    pl_values: list[int] = []
    wp_values: list[int] = []
    ratios: list[Fraction] = []
    caps: list[int] = []
    breakdown = dict.fromkeys(FAILURE_REASONS, 0)
    for s in episodes:
        if not isinstance(s, Mapping):
            raise BadInputError(f"an episode summary must be an object, got {s!r}")
        outcome = s.get("outcome")
        if outcome not in OUTCOMES:
            raise BadInputError(
                f"{_where(s)}: outcome must be one of {', '.join(OUTCOMES)}, got {outcome!r}"
            )
        proposals += _int_field(s, "n_proposals", required=False) or 0
        format_errors += _int_field(s, "format_errors", required=False) or 0
        ep_cap = _int_field(s, "cap", minimum=1, required=False)
        if ep_cap is not None:
            caps.append(ep_cap)
        tok = _tokens(s)
        if tok is not None:
            reporting += 1
            prompt_tokens += tok[0]
            completion_tokens += tok[1]
        if outcome == "error":
            errors += 1
            continue
        n += 1
        if outcome == "success":
            successes += 1
            big_n = _int_field(s, "N", minimum=1, required=True)
            assert big_n is not None
            n_values.append(big_n)
            for name, bucket in (("PL", pl_values), ("waypoints", wp_values)):
                v = _int_field(s, name, required=False)
                if v is not None:
                    bucket.append(v)
            r = _ratio(s)
            if r is not None:
                ratios.append(r)
        else:  # failure
            reasons = s.get("last_failure") or []
            if not isinstance(reasons, list | tuple) or not all(
                isinstance(r, str) for r in reasons
            ):
                raise BadInputError(
                    f"{_where(s)}: last_failure must be a list of strings, got {reasons!r}"
                )
            for reason in set(reasons):  # a reason counts once per episode
                breakdown[reason] = breakdown.get(reason, 0) + 1

    if cap is None:
        cap = max(caps, default=max(n_values, default=0))
    success_at_k: list[float] = []
    if n:
        solved_at = [0] * (cap + 1)
        for v in n_values:
            if v <= cap:
                solved_at[v] += 1
        running = 0
        for k in range(1, cap + 1):
            running += solved_at[k]
            success_at_k.append(_num(Fraction(running, n)))  # type: ignore[arg-type]

    out: dict[str, Any] = {
        "cap": cap if cap else None,
        "errors": errors,
        "failure_breakdown": {k: breakdown[k] for k in sorted(breakdown)},
        "format_error_rate": _num(Fraction(format_errors, proposals)) if proposals else None,
        "format_errors": format_errors,
        "mean_N": _mean(n_values),
        "mean_PL": _mean(pl_values),
        "mean_length_ratio": _mean(ratios),
        "mean_waypoints": _mean(wp_values),
        "n": n,
        "proposals": proposals,
        "success_at_k": success_at_k,
        "success_rate": _num(Fraction(successes, n)) if n else None,
        "successes": successes,
        "tokens": (
            {
                "completion": completion_tokens,
                "episodes_reporting": reporting,
                "prompt": prompt_tokens,
            }
            if reporting
            else None
        ),
        "wilson_95": [_num(b) for b in wilson_interval(successes, n)] if n else None,
    }
    return {k: out[k] for k in sorted(out)}


def aggregate(summaries: Iterable[Mapping[str, Any]], cap: int | None = None) -> dict[str, Any]:
    """The results of a run (or of any pool of episodes), JSON-ready and deterministic.

    Returns {"overall": Stats, "groups": {group_key: Stats}, "suites": {suite: Stats}}, groups
    in `group_order`, suites as handcrafted, random, paper-random, then others by name. Stats:

        n                  episodes, errors excluded
        errors             error episodes (excluded from n, S% and the means)
        successes          successful episodes
        success_rate       successes / n, or null when n == 0
        wilson_95          [lo, hi], the 95% Wilson interval of success_rate, or null
        mean_N             mean proposal index of the success (1 = first try), or null
        mean_PL            mean segments of the successful paths, or null
        mean_waypoints     mean waypoints of the successful paths, or null
        mean_length_ratio  mean path length / oracle shortest, over successes with one, or null
        cap                the k range of success_at_k (null when no episode gives one)
        success_at_k       [fraction of n solved within k proposals for k in 1..cap];
                           [] when n == 0
        proposals          proposals made, error episodes included
        format_errors      proposals that failed to parse, error episodes included
        format_error_rate  format_errors / proposals, or null with no proposals
        failure_breakdown  {reason: failed episodes whose last proposal failed for it}, the five
                           reasons always present (an unknown reason gets its own key)
        tokens             {"prompt", "completion", "episodes_reporting"} summed over the
                           episodes that reported usage (errors included), or null if none did

    `cap`, when given, is used for success_at_k in every Stats; otherwise each pool uses the
    largest episode `cap` in it (see the module docstring for pools that mix caps).
    Floats are rounded to 6 decimals; every Stats has its keys sorted.
    """
    if cap is not None and (not _is_int(cap) or cap < 1):
        raise ValueError(f"aggregate: cap must be an int >= 1 or None, got {cap!r}")
    episodes = list(summaries)
    groups: dict[str, list[Mapping[str, Any]]] = {}
    suites: dict[str, list[Mapping[str, Any]]] = {}
    for s in episodes:
        if not isinstance(s, Mapping):
            raise BadInputError(f"an episode summary must be an object, got {s!r}")
        groups.setdefault(group_key(s), []).append(s)
        suite = s.get("suite")
        if not isinstance(suite, str) or not suite:
            raise BadInputError(f"{_where(s)}: suite must be a non-empty string, got {suite!r}")
        suites.setdefault(suite, []).append(s)
    return {
        "groups": {k: stats(groups[k], cap) for k in group_order(groups)},
        "overall": stats(episodes, cap),
        "suites": {k: stats(suites[k], cap) for k in _suite_order(suites)},
    }
