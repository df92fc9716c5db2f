"""benchmark/identity_cache.py: values remembered by an object's identity."""

from __future__ import annotations

from benchmark.identity_cache import IdentityCache, by_identity


class Thing:
    def __init__(self, value: int):
        self.value = value


def test_the_same_object_is_built_once_and_an_equal_other_object_is_built_again():
    cache: IdentityCache = {}
    builds: list[int] = []

    def build(t: Thing) -> int:
        builds.append(t.value)
        return t.value * 10

    a, b = Thing(1), Thing(1)
    assert by_identity(cache, a, build, limit=8) == 10
    assert by_identity(cache, a, build, limit=8) == 10
    assert by_identity(cache, b, build, limit=8) == 10
    assert builds == [1, 1]


def test_a_tag_keeps_values_of_one_object_apart():
    cache: IdentityCache = {}
    a = Thing(2)
    assert by_identity(cache, a, lambda t: ("small", t.value), limit=8, tag=64) == ("small", 2)
    assert by_identity(cache, a, lambda t: ("large", t.value), limit=8, tag=384) == ("large", 2)
    assert by_identity(cache, a, lambda t: ("other", t.value), limit=8, tag=64) == ("small", 2)


def test_a_full_cache_starts_again_and_never_holds_more_than_its_limit():
    cache: IdentityCache = {}
    things = [Thing(i) for i in range(10)]
    for t in things:
        by_identity(cache, t, lambda x: x.value, limit=4)
        assert len(cache) <= 4
    assert by_identity(cache, things[-1], lambda x: -1, limit=4) == 9  # still remembered
