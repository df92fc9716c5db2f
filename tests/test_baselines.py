"""Baseline agents: they read only prompt text; greedy repairs from hints; random is seeded."""

from __future__ import annotations

from benchmark.loop import run_episode
from benchmark.problems.suites import get_problem, load_suite
from benchmark.providers.base import Message, ModelRequest
from benchmark.providers.baselines import BaselineModel
from benchmark.providers.registry import make_model
from benchmark.runs.config import PRESETS, RunConfig


def _run(kind: str, problem_id: str, hints: str = "collision", **kw):
    c = RunConfig(model=f"baseline:{kind}", hints=PRESETS[hints], preset=hints, **kw)
    return run_episode(get_problem(problem_id), c, BaselineModel(kind), 0).summary


def test_straight_goes_centre_to_centre():
    s = _run("straight", "box-boundary")
    assert s["outcome"] == "success" and s["N"] == 1 and s["PL"] == 1


def test_straight_fails_when_an_obstacle_is_in_the_way():
    assert _run("straight", "easy")["outcome"] == "failure"


def test_greedy_repairs_simple_problems_from_collision_hints():
    for pid in ("easy", "wall", "box"):
        assert _run("greedy", pid)["outcome"] == "success", pid


def test_greedy_does_not_solve_everything():
    outcomes = [_run("greedy", p.id)["outcome"] for p in load_suite("handcrafted")]
    assert "failure" in outcomes and "success" in outcomes


def test_greedy_works_under_every_preset_and_protocol():
    for preset in PRESETS:
        for protocol in ("paper", "chat"):
            s = _run("greedy", "wall", preset, protocol=protocol)
            assert s["outcome"] in ("success", "failure")


def test_random_is_seeded_by_the_request_seed():
    model = BaselineModel("random")
    req = ModelRequest((Message("user", _prompt()),), seed=5)
    assert model.complete(req).text == model.complete(req).text
    other = model.complete(ModelRequest((Message("user", _prompt()),), seed=6)).text
    assert other != model.complete(req).text


def test_random_without_seed_uses_prompt_hash_and_trial():
    model = BaselineModel("random")
    a = model.complete(ModelRequest((Message("user", _prompt()),), trial=0)).text
    b = model.complete(ModelRequest((Message("user", _prompt()),), trial=1)).text
    assert a != b
    assert a == model.complete(ModelRequest((Message("user", _prompt()),), trial=0)).text


def test_unknown_baseline_is_bad_input():
    import pytest

    from benchmark.errors import BadInputError

    with pytest.raises(BadInputError, match="baseline:greedy"):
        make_model("baseline:genius")
    with pytest.raises(BadInputError):
        make_model("openai-nonexistent:x")


def _prompt() -> str:
    from benchmark.prompts.render import render_initial

    return render_initial(get_problem("easy"), workspace=True, image=False)
