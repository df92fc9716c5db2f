"""Conformance with the paper's recorded runs (shared/reference/paper_runs_sample.jsonl).

Every proposal that has geometry is re-checked on the paper-random problem whose
`source.paper_key` is the line's `problem`, with `workspace_check=False` (the paper's
framework never checked the workspace). In the sample `iteration` counts from 0, while the
segment and obstacle numbers inside `recomputed` count from 1.

Those verdicts were computed in floating point; where exact arithmetic disagrees, exact wins.
DISAGREEMENTS lists every such case with its reason, so a new disagreement fails the suite,
and so does a listed one that goes away. Everything skips when the reference folder is absent
(set HINTBENCH_REFERENCE to point elsewhere).
"""

from __future__ import annotations

from typing import Any

import pytest
from shared_data import REFERENCE as REFERENCE_DIR
from shared_data import skip_reason

from benchmark.checker import check_path, parse_path
from benchmark.geometry.numbers import loads_exact
from benchmark.problems.suites import load_suite

SAMPLE = REFERENCE_DIR / "paper_runs_sample.jsonl"
SKIP_REASON = skip_reason(SAMPLE)

# (model, problem, iteration, field) -> (recorded value, exact value, why exact differs)
DISAGREEMENTS: dict[tuple[str, str, int, str], tuple[Any, Any, str]] = {}
_TOUCH_AT_A_VERTEX = (
    "waypoint 5 (1-based), (15.1, 16.2), is exactly a vertex of obstacle 1; segments 4 and 5 "
    "end and start there, so both touch the closed obstacle and collide. The float half-plane "
    "test put the vertex a rounding error outside and called the path collision-free."
)
for _field, _recorded, _exact in [
    ("first_colliding_segment", None, 4),
    ("colliding_obstacles_first_segment", [], [1]),
    ("success", True, False),
    ("framework_verdict_success", True, False),
    ("episode_success", True, False),  # this was the episode's last proposal
]:
    DISAGREEMENTS[("claude-3-5-sonnet-20240620", "3_Obstacles/random_env_19", 5, _field)] = (
        _recorded, _exact, _TOUCH_AT_A_VERTEX)


def _episodes() -> list[dict[str, Any]]:
    if not SAMPLE.exists():
        return []
    return [loads_exact(line) for line in SAMPLE.read_text().splitlines() if line.strip()]


EPISODES = _episodes()
PROPOSALS = [(ep, it) for ep in EPISODES if ep["geometry_available"] for it in ep["iterations"]]
needs_reference = pytest.mark.skipif(not EPISODES, reason=SKIP_REASON)


def _problems_by_key():
    return {p.source["paper_key"]: p for p in load_suite("paper-random")}


def _model(episode) -> str:
    return episode["model"].split()[0]


def exact_fields(problem, iteration, *, engine="exact") -> dict[str, Any]:
    """The recorded fields, recomputed exactly, numbered as the sample numbers them."""
    v = check_path(problem, parse_path(iteration["path"]), engine=engine, workspace_check=False)
    first = None if v.first_collision is None else v.first_collision + 1
    obstacles = [] if v.first_collision is None else [h.obstacle + 1 for h in v.collisions[0].hits]
    return {
        "starts_in_init": v.starts_in_init,
        "ends_in_goal": v.ends_in_goal,
        "first_colliding_segment": first,
        "colliding_obstacles_first_segment": obstacles,
        "success": v.valid,
        "framework_verdict_success": v.valid,
    }


def recorded_fields(episode, iteration) -> dict[str, Any]:
    fields = dict(iteration["recomputed"])
    fields["framework_verdict_success"] = iteration["framework_verdict_success"]
    # The episode's outcome is its last proposal's verdict, when the log holds the whole
    # episode (some logs are partial: `episode_complete` is false there).
    if episode["episode_complete"] and iteration is episode["iterations"][-1]:
        fields["episode_success"] = episode["episode_success"]
    return fields


def disagreements(episode, iteration, problem) -> dict[tuple, tuple[Any, Any]]:
    mine = exact_fields(problem, iteration)
    mine["episode_success"] = mine["success"]
    found = {}
    for field, recorded in recorded_fields(episode, iteration).items():
        if mine[field] != recorded:
            key = (_model(episode), episode["problem"], iteration["iteration"], field)
            found[key] = (recorded, mine[field])
    return found


# --- edge cases -----------------------------------------------------------------------------
def test_reference_location_is_resolvable():
    if not EPISODES:
        pytest.skip(SKIP_REASON)
    assert SAMPLE.is_file()


@needs_reference
def test_episodes_with_geometry_are_exactly_those_whose_problem_file_was_published():
    # The sample's flag predates the problems recovered from the run prompts: it says whether
    # the problem is among paper_random.json's 63. Every sampled problem is shipped by now.
    keys = _problems_by_key()
    for ep in EPISODES:
        from_file = ep["problem"] in keys and "recovered" not in keys[ep["problem"]].source
        assert ep["geometry_available"] == from_file, ep["problem"]
        assert ep["problem"] in keys, ep["problem"]


@needs_reference
def test_iterations_count_from_zero():
    for ep in EPISODES:
        assert [it["iteration"] for it in ep["iterations"]] == list(range(len(ep["iterations"])))


@needs_reference
def test_the_vertex_touch_is_a_collision_for_z3_too():
    problem = _problems_by_key()["3_Obstacles/random_env_19"]
    ep = next(e for e in EPISODES if e["problem"] == "3_Obstacles/random_env_19"
              and _model(e).startswith("claude"))
    it = ep["iterations"][5]
    for engine in ("exact", "z3"):
        fields = exact_fields(problem, it, engine=engine)
        assert (fields["first_colliding_segment"], fields["success"]) == (4, False)


# --- the table: every proposal with geometry ------------------------------------------------
@needs_reference
def test_the_disagreement_list_is_exact():
    """Every disagreement is listed, with the values it has, and every listed one still occurs."""
    keys = _problems_by_key()
    found: dict[tuple, tuple[Any, Any]] = {}
    for ep, it in PROPOSALS:
        found |= disagreements(ep, it, keys[ep["problem"]])
    assert found == {k: (rec, ex) for k, (rec, ex, _why) in DISAGREEMENTS.items()}
    assert len(PROPOSALS) == 93


@pytest.mark.parametrize(
    ("episode", "iteration"),
    [pytest.param(ep, it, id=f"{_model(ep)[:6]}-{ep['problem']}-{it['iteration']}")
     for ep, it in PROPOSALS]
    or [pytest.param(None, None, marks=pytest.mark.skip(reason=SKIP_REASON))],
)
def test_each_proposal_matches_its_recorded_verdict(episode, iteration):
    problem = _problems_by_key()[episode["problem"]]
    found = disagreements(episode, iteration, problem)
    listed = {k: (rec, ex) for k, (rec, ex, _why) in DISAGREEMENTS.items()
              if k[:3] == (_model(episode), episode["problem"], iteration["iteration"])}
    assert found == listed
