"""Prompts: the worked example, exact coordinates, workspace omission, engine independence."""

from __future__ import annotations

import pytest

from benchmark.checker import check_path, parse_path
from benchmark.hints.bundle import build_hints
from benchmark.problems.suites import all_ids, get_problem
from benchmark.prompts.example import EXAMPLE_PATH, EXAMPLE_PROBLEM
from benchmark.prompts.render import render_feedback, render_initial, template_hash
from benchmark.providers.prompt_reader import read_feedback, read_problem


def test_worked_example_solution_is_valid():
    assert check_path(EXAMPLE_PROBLEM, EXAMPLE_PATH).valid


def test_coordinates_printed_exactly_as_in_the_file():
    text = render_initial(get_problem("canyon"), workspace=True, image=False)
    assert "(0.866025, 0.5)" in text
    assert "(-3.232051, 1.598076)" in text


def test_no_workspace_prompt_omits_the_workspace():
    p = get_problem("maze")
    with_ws = render_initial(p, workspace=True, image=False)
    without = render_initial(p, workspace=False, image=False)
    assert "Workspace:" in with_ws and "inside the workspace" in with_ws
    assert "Workspace:" not in without and "workspace" not in without.lower()


def test_image_sentence_only_when_an_image_is_attached():
    p = get_problem("easy")
    assert "image" not in render_initial(p, workspace=True, image=False).lower()
    assert "An image of this map is attached" in render_initial(p, workspace=True, image=True)


def test_template_hash_is_a_stable_sha256():
    assert template_hash() == template_hash()
    assert len(template_hash()) == 64


def test_answer_format_is_stated():
    text = render_initial(get_problem("easy"), workspace=True, image=False)
    assert "new_path = [(x1, y1), (x2, y2), ...]" in text
    assert "explain your reasoning" in text


@pytest.mark.parametrize("problem_id", all_ids())
def test_prompt_carries_the_whole_problem(problem_id):
    """The baselines parse the problem back out of the prompt text: it must be exact."""
    p = get_problem(problem_id)
    back = read_problem(render_initial(p, workspace=True, image=False))
    assert back.init == p.init and back.goal == p.goal
    assert back.obstacles == p.obstacles and back.workspace == p.workspace


COLLIDING = {
    "easy": "[[0.5, 0.5], [4.5, 4.5]]",
    "maze": "[[0.5, 3.5], [6.5, 4.75], [8, 8]]",
    "canyon": "[[0.3, 0.6], [0, 3], [2, -1]]",
    "spiral": "[[1, 1], [4.5, 4.5], [5, 5]]",
    "scots": "[[0.6, 0.6], [9.6, 9.6]]",
}


@pytest.mark.parametrize("problem_id", sorted(COLLIDING))
def test_exact_and_z3_send_byte_identical_feedback(problem_id):
    p = get_problem(problem_id)
    path = parse_path(COLLIDING[problem_id])
    texts = []
    for engine in ("exact", "z3"):
        verdict = check_path(p, path, engine=engine)
        hints = build_hints(p, ("collision", "free_space", "prefix"), 3, path, verdict, None)
        texts.append(render_feedback(p, hints, workspace=True, image=False, self_contained=True))
    assert texts[0] == texts[1]
    assert "Collision: segment" in texts[0]


def test_feedback_numbers_segments_from_one_and_is_readable_back():
    p = get_problem("easy")
    path = parse_path("[[0.5, 0.5], [4.5, 4.5], [9, 9]]")
    verdict = check_path(p, path)
    hints = build_hints(p, ("collision", "prefix"), 3, path, verdict, None)
    text = render_feedback(p, hints, workspace=True, image=False, self_contained=True)
    fb = read_feedback(text)
    assert fb is not None
    assert fb.collisions == [(1, [2])]
    assert fb.goal_ok is False and fb.start_ok is True
    assert fb.outside == [3]
    assert fb.prefix == [path[0]]
    assert fb.previous_path == list(path)


def test_parse_error_feedback_repeats_the_format():
    p = get_problem("easy")
    hints = build_hints(p, ("collision",), 3, None, None, "the path is empty")
    text = render_feedback(p, hints, workspace=True, image=False, self_contained=False)
    assert "Your answer could not be read: the path is empty." in text
    assert "new_path = [(x1, y1), (x2, y2), ...]" in text
    assert "## Your problem" not in text  # chat protocol: the problem is in the history


@pytest.mark.parametrize("answer_format, disc", [("text", False), ("json", False),
                                                  ("text", True), ("json", True)])
def test_template_edits_bump_the_benchmark_version(answer_format, disc):
    from benchmark import BENCHMARK_VERSION
    from benchmark.prompts.render import RELEASED_TEMPLATE_HASHES

    released = RELEASED_TEMPLATE_HASHES.get(BENCHMARK_VERSION, {})
    key = f"{answer_format}+disc" if disc else answer_format
    assert released.get(key) == template_hash(answer_format, disc=disc), (
        f"the {answer_format} prompt templates changed: bump BENCHMARK_VERSION in "
        "benchmark/__init__.py, add the new hashes to RELEASED_TEMPLATE_HASHES and re-record "
        "every shipped run in the same change"
    )


def test_the_text_template_set_is_the_one_released_first():
    """Adding the json format left the text set byte-identical: no text run re-recorded."""
    from benchmark.prompts.render import RELEASED_TEMPLATE_HASHES

    assert template_hash("text") == RELEASED_TEMPLATE_HASHES["1"]["text"] == (
        "5d256d16aedbbcbdac738c9af9420b4ed77da2576748433c008f0956fb88c6c3")
    assert template_hash("json") != template_hash("text")
