"""Values built from a frozen object (a problem, a polygon), remembered by the object's identity.

A cache is keyed by `(id(obj), tag)` and holds the object itself, so an id cannot be reused
while its entry lives. Keying by the object's value would hash its Fractions on every lookup,
which costs as much as many of the values kept. A full cache is emptied and starts again.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any, TypeVar

T = TypeVar("T")
Obj = TypeVar("Obj")

IdentityCache = dict[tuple[int, Hashable], tuple[Any, Any]]


def by_identity(cache: IdentityCache, obj: Obj, build: Callable[[Obj], T], *, limit: int,
                tag: Hashable = None) -> T:
    """`build(obj)`, computed once per object (and `tag`) while the entry lives; the cache
    holds at most `limit` entries."""
    key = (id(obj), tag)
    hit = cache.get(key)
    if hit is not None and hit[0] is obj:
        return hit[1]  # type: ignore[no-any-return]
    value = build(obj)
    if len(cache) >= limit:
        cache.clear()
    cache[key] = (obj, value)
    return value
