"""Estimated cost of a run in USD, from its token totals and a dated price table.

The price table is package data (`benchmark/site/prices.json`): per provider model id
(`openai:gpt-4o-2024-08-06`, as `--model` takes it), USD per million input and output tokens,
the date the prices were read (`as_of`) and where each came from. A row whose id ends in `*`
matches every id starting with the rest (fine-tuned ids carry their owner's names).

The rule, in this order (`estimated_cost`):

* a run served from this machine (a baseline, in-process or through serve-baseline, or any model
  on 127.0.0.1 / localhost) costs $0: nobody was billed;
* a run without token totals has no cost ("-");
* a hosted model is priced only where it was served by its provider's own API (no base URL, or
  the provider's host) and the table lists its id; anything else is "no price", never a guess
  (a provider's id served by another host may be billed at another rate).

The cost is input tokens x input price / 1e6 + output tokens x output price / 1e6, exactly
(fractions). Where fewer episodes reported usage than the run holds, the cost is a lower bound
and says so. Every cost is an estimate: list prices only, no batch or caching discounts.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from decimal import Decimal
from fractions import Fraction
from functools import lru_cache
from importlib import resources
from typing import Any

from benchmark.errors import HintbenchError
from benchmark.site.runinfo import SiteRun
from benchmark.site.usage import tokens_are_synthetic

__all__ = ["Cost", "Price", "PriceTable", "cost_text", "estimated_cost", "load_prices",
           "parse_prices", "token_totals"]

# The provider's own API host, per PROVIDER of PROVIDER:MODEL.
OFFICIAL_HOSTS = {"openai": "api.openai.com", "anthropic": "api.anthropic.com",
                  "gemini": "generativelanguage.googleapis.com"}
MILLION = 1_000_000


class PriceTableError(HintbenchError):
    """prices.json is malformed (a packaging bug: the file ships with hintbench)."""


@dataclass(frozen=True)
class Price:
    model: str  # PROVIDER:MODEL, or a prefix ending in "*"
    input_per_mtok: Fraction  # USD per million input (prompt) tokens
    output_per_mtok: Fraction  # USD per million output (completion) tokens
    source: str

    def matches(self, model: str) -> bool:
        if self.model.endswith("*"):
            return model.startswith(self.model[:-1])
        return model == self.model


@dataclass(frozen=True)
class PriceTable:
    as_of: str  # the date the prices were read, YYYY-MM-DD
    note: str
    prices: tuple[Price, ...]

    def find(self, model: str) -> Price | None:
        """The row for `model`: an exact id first, then the longest matching prefix."""
        exact = [p for p in self.prices if p.model == model]
        if exact:
            return exact[0]
        prefixes = [p for p in self.prices if p.model.endswith("*") and p.matches(model)]
        return max(prefixes, key=lambda p: len(p.model), default=None)


@dataclass(frozen=True)
class Cost:
    usd: Fraction | None  # None: no cost can be given (see `basis`)
    basis: str  # "local", "priced", "no price" or "no tokens"
    partial: bool = False  # fewer episodes reported usage than the run holds: a lower bound
    price: Price | None = None


def _money(value: Any, where: str) -> Fraction:
    if not isinstance(value, str):
        raise PriceTableError(f"prices.json: {where} must be a decimal string, e.g. \"2.50\"")
    try:
        out = Fraction(value)
    except (ValueError, ZeroDivisionError):
        raise PriceTableError(f"prices.json: {where} = {value!r} is not a number") from None
    if out < 0:
        raise PriceTableError(f"prices.json: {where} is negative")
    return out


def parse_prices(doc: Any) -> PriceTable:
    """The price table from prices.json's parsed contents (pure; raises PriceTableError)."""
    if not isinstance(doc, dict) or doc.get("kind") != "hintbench-prices":
        raise PriceTableError("prices.json is not a hintbench price table")
    rows = doc.get("prices")
    if not isinstance(rows, list) or not isinstance(doc.get("as_of"), str):
        raise PriceTableError("prices.json needs `as_of` (a date) and a `prices` list")
    prices = []
    for i, row in enumerate(rows):
        if not isinstance(row, dict) or not isinstance(row.get("model"), str):
            raise PriceTableError(f"prices.json: row {i} needs a `model`")
        prices.append(Price(row["model"], _money(row.get("input_per_mtok"), f"{row['model']} "
                                                 "input_per_mtok"),
                            _money(row.get("output_per_mtok"), f"{row['model']} output_per_mtok"),
                            str(row.get("source") or "")))
    return PriceTable(doc["as_of"], str(doc.get("note") or ""), tuple(prices))


@lru_cache(maxsize=1)
def load_prices() -> PriceTable:
    """The shipped price table (read once)."""
    text = resources.files("benchmark.site").joinpath("prices.json").read_text("utf-8")
    return parse_prices(json.loads(text))


def token_totals(run: SiteRun) -> tuple[int | None, int | None, bool]:
    """(input tokens, output tokens, partial) from the run's results; partial where fewer
    episodes reported usage than the run holds."""
    overall = run.results.get("overall") or {}
    tokens = overall.get("tokens") or {}
    prompt, completion = tokens.get("prompt"), tokens.get("completion")
    reporting, n = tokens.get("episodes_reporting"), overall.get("n")
    # `episodes_reporting` counts error episodes too (runs.metrics.aggregate); `n` does not.
    raw_errors = overall.get("errors")
    errors: int = raw_errors if isinstance(raw_errors, int) else 0
    partial = isinstance(reporting, int) and isinstance(n, int) and reporting < n + errors
    return (prompt if isinstance(prompt, int) else None,
            completion if isinstance(completion, int) else None, partial)


def _is_local(run: SiteRun) -> bool:
    return run.provider == "baseline" or run.is_reference or run.is_loopback


def estimated_cost(run: SiteRun, table: PriceTable | None = None) -> Cost:
    """The run's estimated cost by the module's rule."""
    if _is_local(run):
        return Cost(Fraction(0), "local")
    prompt, completion, partial = token_totals(run)
    if prompt is None or completion is None:
        return Cost(None, "no tokens")
    official = OFFICIAL_HOSTS.get(run.provider)
    if official is None or run.host not in ("", official):
        return Cost(None, "no price")
    price = (table or load_prices()).find(str(run.config.get("model", "")))
    if price is None:
        return Cost(None, "no price")
    usd = (prompt * price.input_per_mtok + completion * price.output_per_mtok) / MILLION
    return Cost(usd, "priced", partial, price)


def cost_text(cost: Cost) -> str:
    """"$0.00", "$1.23", "<$0.01", ">=$0.42" (a lower bound), "no price" or "-"."""
    if cost.usd is None:
        return "no price" if cost.basis == "no price" else "-"
    if cost.usd == 0:
        return "$0.00"
    if cost.usd < Fraction(1, 100):
        text = "<$0.01"
    else:
        cents = round(cost.usd * 100)  # half to even, on the exact fraction
        text = f"${cents // 100}.{cents % 100:02d}"
    return (">=" + text) if cost.partial else text


def _thousands(n: int | None) -> str:
    """A compact count: 950, 12.3k, 1.2M ("-" for none)."""
    if n is None:
        return "-"
    if n < 1000:
        return str(n)
    if n < 999_950:
        return f"{n / 1000:.1f}k"
    return f"{n / MILLION:.1f}M"


def cost_cells(run: SiteRun, table: PriceTable | None = None) -> dict[str, Any]:
    """The index's and the data files' token and cost fields of one run."""
    table = table or load_prices()
    prompt, completion, partial = token_totals(run)
    cost = estimated_cost(run, table)
    return {"input_tokens": prompt, "output_tokens": completion, "tokens_partial": partial,
            "tokens_text": f"{_thousands(prompt)} / {_thousands(completion)}",
            "estimated_cost_usd": None if cost.usd is None else float(round(cost.usd, 6)),
            "cost_text": cost_text(cost), "cost_basis": cost.basis,
            "cost_sort": float(cost.usd) if cost.usd is not None else -1.0,
            "cost_title": _cost_title(cost, table), "price_as_of": table.as_of,
            "tokens_synthetic": tokens_are_synthetic(run)}


def _decimal(x: Fraction) -> str:
    """A price as the table wrote it, give or take trailing zeros: 2.5, 0.075, 15."""
    return format((Decimal(x.numerator) / Decimal(x.denominator)).normalize(), "f")


def _cost_title(cost: Cost, table: PriceTable) -> str:
    if cost.basis == "local":
        return "served from this machine: nobody was billed"
    if cost.basis == "no tokens":
        return "the run reported no token counts"
    if cost.basis == "no price" or cost.price is None:
        return ("no price: the price table has no row for this model served by this host, "
                "and a price is never guessed")
    bound = "; a lower bound: some episodes reported no usage" if cost.partial else ""
    return (f"estimated: {_decimal(cost.price.input_per_mtok)} / "
            f"{_decimal(cost.price.output_per_mtok)} USD per "
            f"million input / output tokens, {cost.price.source}, on {table.as_of}{bound}")
