"""The PRNG and the random problem generator: edge cases, known answers, then properties."""

from __future__ import annotations

from collections import Counter
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmark.checker import check_path
from benchmark.errors import BadInputError, PlannerError
from benchmark.geometry.polygon import polygons_intersect
from benchmark.planner import difficulty_of
from benchmark.problems.generator import (
    GOAL,
    START,
    generate,
    generate_to_dir,
    tile_bounds,
    tiles_per_side,
)
from benchmark.problems.io import dump_problem
from benchmark.problems.prng import PRNG_NAME, SplitMix64, Xoshiro256StarStar
from benchmark.problems.suites import DATA_DIR, suite_ids

# --- PRNG: edge cases -------------------------------------------------------------------------


def test_randbelow_one_consumes_nothing():
    rng, twin = Xoshiro256StarStar.from_seed(5), Xoshiro256StarStar.from_seed(5)
    assert rng.randbelow(1) == 0
    assert rng.next() == twin.next()


def test_randbelow_rejects_instead_of_folding():
    # n = 3 uses the top 2 bits of each output and throws away the value 3.
    rng, raw = Xoshiro256StarStar.from_seed(0), Xoshiro256StarStar.from_seed(0)
    expected = []
    while len(expected) < 20:
        top = raw.next() >> 62
        if top < 3:
            expected.append(top)
    assert [rng.randbelow(3) for _ in range(20)] == expected


@pytest.mark.parametrize("bad", [0, -1, (1 << 64) + 1, True])
def test_randbelow_bad_bounds(bad):
    with pytest.raises(ValueError):
        Xoshiro256StarStar.from_seed(0).randbelow(bad)


def test_bad_seeds_and_states():
    for seed in (-1, 1 << 64, 1.0, True):
        with pytest.raises(ValueError):
            Xoshiro256StarStar.from_seed(seed)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        Xoshiro256StarStar((0, 0, 0, 0))


def test_sample_all_is_a_permutation_and_none_is_empty():
    rng = Xoshiro256StarStar.from_seed(1)
    assert sorted(rng.sample_indices(9, 9)) == list(range(9))
    assert rng.sample_indices(9, 0) == []
    with pytest.raises(ValueError):
        rng.sample_indices(3, 4)


# --- PRNG: known answers ----------------------------------------------------------------------
# SplitMix64 seed 0 is the published sequence; xoshiro256** from state (1, 2, 3, 4) is derived
# by hand from the reference update (11520 = rotl(2 * 5, 7) * 9, then 0, ...); the seeded
# xoshiro values come from the authors' C code (splitmix64.c + xoshiro256starstar.c) compiled
# separately.


def test_splitmix64_seed_0():
    sm = SplitMix64(0)
    assert [sm.next() for _ in range(3)] == [
        0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_xoshiro_state_1_2_3_4():
    rng = Xoshiro256StarStar((1, 2, 3, 4))
    assert [rng.next() for _ in range(4)] == [11520, 0, 1509978240, 1215971899390074240]


@pytest.mark.parametrize(("seed", "outputs"), [
    (0, [0x99EC5F36CB75F2B4, 0xBF6E1F784956452A, 0x1A5F849D4933E6E0, 0x6AA594F1262D2D2C]),
    (12345, [0xBE6A36374160D49B, 0x214AAA0637A688C6, 0xF69D16DE9954D388]),
])
def test_xoshiro_seeded_by_splitmix64(seed, outputs):
    rng = Xoshiro256StarStar.from_seed(seed)
    assert [rng.next() for _ in outputs] == outputs


def test_derived_draws_seed_0():
    rng = Xoshiro256StarStar.from_seed(0)
    assert [rng.randbelow(10) for _ in range(5)] == [9, 1, 6, 6, 8]


# --- PRNG: properties -------------------------------------------------------------------------


@given(st.integers(0, (1 << 64) - 1), st.integers(1, 1 << 64))
def test_randbelow_in_range(seed, n):
    rng = Xoshiro256StarStar.from_seed(seed)
    assert all(0 <= rng.randbelow(n) < n for _ in range(5))


@given(st.integers(0, 1000), st.integers(1, 30), st.data())
def test_sample_indices_distinct(seed, n, data):
    k = data.draw(st.integers(0, n))
    picked = Xoshiro256StarStar.from_seed(seed).sample_indices(n, k)
    assert len(set(picked)) == k and all(0 <= i < n for i in picked)


def test_randbelow_is_roughly_uniform():
    rng = Xoshiro256StarStar.from_seed(2024)
    counts = Counter(rng.randbelow(6) for _ in range(6000))
    assert set(counts) == set(range(6)) and all(850 < c < 1150 for c in counts.values())


# --- generator: edge cases --------------------------------------------------------------------


@pytest.mark.parametrize("args", [(0, 1, 0), (11, 1, 0), (1, 0, 0), (1, 1, -1), (1, 1, 1 << 64),
                                  (True, 1, 0), (1, 1, "3")])
def test_bad_arguments(args):
    with pytest.raises(BadInputError):
        generate(*args)


def test_ten_obstacles_work():
    problems = generate(10, 2, seed=99)
    assert all(p.n_obstacles == 10 for p in problems)
    assert all(check_path(p, _certificate(p)).valid for p in problems)


def test_more_than_a_hundred_gets_three_digits():
    problems = generate(1, 101, seed=7)
    assert problems[0].id == "rand-k1-000" and problems[-1].id == "rand-k1-100"
    assert problems[-1].name == "Random 1 obstacle #100"


def test_ids_names_and_source():
    (problem,) = generate(3, 1, seed=5)
    assert problem.id == "rand-k3-00" and problem.suite == "random"
    assert problem.name == "Random 3 obstacles #00"
    assert problem.source["prng"] == PRNG_NAME
    assert {k: problem.source[k] for k in ("generator", "seed", "obstacles", "index")} == {
        "generator": "hintbench", "seed": 5, "obstacles": 3, "index": 0}


# --- generator: known answers -----------------------------------------------------------------


@pytest.mark.parametrize(("k", "g"), [(1, 2), (3, 2), (4, 3), (8, 3), (9, 4), (10, 4)])
def test_tiles_per_side(k, g):
    assert tiles_per_side(k) == g


@pytest.mark.parametrize(("t", "g", "bounds"), [
    (0, 2, (0, 110, 0, 110)),
    (3, 2, (90, 200, 90, 200)),
    (1, 3, (56, 143, 0, 76)),  # floor(200/3) - 10 = 56, floor(400/3) + 10 = 143
    (15, 4, (140, 200, 140, 200)),
])
def test_tile_bounds(t, g, bounds):
    assert tile_bounds(t, g) == bounds


@pytest.mark.parametrize("k", range(1, 6))
def test_shipped_random_suite_regenerates_byte_for_byte(k):
    shipped = [pid for pid in suite_ids("random") if pid.startswith(f"rand-k{k}-")]
    problems = generate(k, 20, seed=k)
    assert [p.id for p in problems] == shipped
    for problem in problems:
        assert (DATA_DIR / "random" / f"{problem.id}.json").read_text() == dump_problem(problem)


def test_generate_to_dir_matches_the_shipped_files(tmp_path):
    paths = generate_to_dir(2, 20, 2, tmp_path)
    assert len(paths) == 20
    for path in paths:
        assert path.read_bytes() == (DATA_DIR / "random" / path.name).read_bytes()


def test_unsolvable_draw_is_redrawn_from_the_same_stream(monkeypatch):
    import benchmark.problems.generator as generator

    real = generator.certify
    calls = []

    def fail_first(problem):
        calls.append(problem)
        if len(calls) == 1:
            raise PlannerError("no path found with clearance ≥ 0.001 (simulated)")
        return real(problem)

    monkeypatch.setattr(generator, "certify", fail_first)
    (redrawn,) = generate(3, 1, seed=3)
    assert redrawn.source["redraws"] == 1
    assert redrawn.obstacles != calls[0].obstacles  # the stream moved on
    # Without the failure, the first draw is what the untouched generator returns.
    monkeypatch.setattr(generator, "certify", real)
    assert generate(3, 1, seed=3)[0].obstacles == calls[0].obstacles


def test_difficulty_is_the_oracles():
    for problem in generate(4, 3, seed=11):
        assert problem.difficulty == difficulty_of(problem)


# --- generator: properties --------------------------------------------------------------------


def _certificate(problem):
    return [(Fraction(x), Fraction(y)) for x, y in problem.difficulty["certificate"]]


@settings(max_examples=15)  # each example solves two problems with up to 10 obstacles
@given(st.integers(1, 10), st.integers(0, (1 << 64) - 1))
def test_instances_follow_the_method(k, seed):
    g = tiles_per_side(k)
    tiles = [tile_bounds(t, g) for t in range(g * g)]
    for problem in generate(k, 2, seed):
        assert problem.n_obstacles == k
        for obstacle in problem.obstacles:
            assert len(obstacle.vertices) == 4
            assert all((10 * c).denominator == 1 for v in obstacle.vertices for c in v)
            assert not polygons_intersect(obstacle, START)
            assert not polygons_intersect(obstacle, GOAL)
            assert any(all(x0 <= 10 * x <= x1 and y0 <= 10 * y <= y1 for x, y in obstacle.vertices)
                       for x0, x1, y0, y1 in tiles)
        assert check_path(problem, _certificate(problem)).valid
        assert all((1000 * c).denominator == 1 for p in _certificate(problem) for c in p)


@settings(max_examples=10)
@given(st.integers(1, 10), st.integers(0, 2**32))
def test_generation_is_deterministic_and_prefix_stable(k, seed):
    first = [dump_problem(p) for p in generate(k, 2, seed)]
    assert [dump_problem(p) for p in generate(k, 2, seed)] == first
    assert [dump_problem(p) for p in generate(k, 1, seed)] == first[:1]
