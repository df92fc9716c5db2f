"""What a disc robot's model reads (issue 31): prompts, hints and images state the radius,
while a point robot's are byte for byte what they were. Edge cases, known answers, properties.
"""

from __future__ import annotations

import io
import json
from dataclasses import replace
from fractions import Fraction

import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image
from strategies import problems

from benchmark.checker import check_path, parse_path
from benchmark.checker.verdict import clearance_shown
from benchmark.hints.bundle import build_hints, hints_to_json
from benchmark.hints.free_space import free_space_hint
from benchmark.hints.image import DISC_PALETTE, PALETTE, render_map
from benchmark.problems.suites import get_problem
from benchmark.prompts.example import DISC_EXAMPLE_RADIUS, EXAMPLE_PATH, EXAMPLE_PROBLEM
from benchmark.prompts.render import render_feedback, render_initial, template_hash
from benchmark.runs.manifest import build_manifest

F = Fraction
EASY_DISC = get_problem("easy-disc")  # radius 1
EASY_PATH = parse_path("[[0.5, 0.5], [1.5, 1.5], [3.5, 1.5], [4.5, 4.5]]")


def feedback(problem, path, kinds=("collision", "prefix", "free_space"), engine="exact",
             answer_format="text"):
    verdict = check_path(problem, path, engine=engine)
    hints = build_hints(problem, kinds, 3, path, verdict, None)
    return hints, render_feedback(problem, hints, workspace=True, image=False,
                                  self_contained=True, answer_format=answer_format)


# --- edge cases ---------------------------------------------------------------------------

def test_the_point_prompts_do_not_change_and_never_mention_a_radius():
    point = get_problem("easy")
    text = render_initial(point, workspace=True, image=False)
    assert "radius" not in text and "point robot" in text
    assert template_hash("text") == "5d256d16aedbbcbdac738c9af9420b4ed77da2576748433c008f0956fb88c6c3"
    assert template_hash("text", disc=True) != template_hash("text")
    assert template_hash("json", disc=True) not in (template_hash("json"),
                                                   template_hash("text", disc=True))


@pytest.mark.parametrize("answer_format", ["text", "json"])
def test_a_disc_prompt_states_the_radius_and_what_it_means(answer_format):
    text = render_initial(EASY_DISC, workspace=True, image=False, answer_format=answer_format)
    assert "The robot is a disc of radius 1" in text
    assert "farther than 1 from every obstacle" in text
    assert "Coming exactly 1 close counts as a collision" in text
    assert "at least 1 from each of its edges" in text
    assert "Robot: a disc of radius 1" in text
    assert "point robot" not in text
    assert "A solved example (for a robot of radius 0.5)" in text
    assert DISC_EXAMPLE_RADIUS == F("0.5")
    assert ("new_path =" in text) is (answer_format == "text")


def test_without_the_workspace_check_the_disc_prompt_drops_the_workspace_rule():
    text = render_initial(EASY_DISC, workspace=False, image=False)
    assert "Workspace" not in text and "inside the workspace" not in text


def test_the_disc_example_is_valid_at_its_stated_radius():
    disc = replace(EXAMPLE_PROBLEM, radius=DISC_EXAMPLE_RADIUS)
    assert check_path(disc, EXAMPLE_PATH).valid
    assert not check_path(replace(EXAMPLE_PROBLEM, radius=F(1)), EXAMPLE_PATH).valid


def test_a_near_miss_says_how_close_and_where():
    hints, text = feedback(EASY_DISC, EASY_PATH)
    assert ("Collision: segment 3 from (3.5, 1.5) to (4.5, 4.5) passes 0.6324 from obstacle 2, "
            "closest at (3.6, 1.8); the robot needs more than 1.") in text
    hit = hints_to_json(hints)["collision"]["segments"][2]["hits"][1]
    assert hit == {"obstacle": 2, "contact": ["3.6", "1.8"], "clearance": "0.6324"}


def test_a_crossing_says_it_runs_into_the_obstacle():
    path = parse_path("[[0.5, 0.5], [3, 0.5], [4.5, 4.5]]")
    _, text = feedback(EASY_DISC, path)
    assert ("Collision: segment 1 from (0.5, 0.5) to (3, 0.5) runs into obstacle 1 at "
            "(2.5, 0.5).") in text


def test_the_hint_is_the_same_whichever_engine_decided():
    for path in (EASY_PATH, parse_path("[[0.5, 0.5], [3, 0.5], [4.5, 4.5]]")):
        assert feedback(EASY_DISC, path)[1] == feedback(EASY_DISC, path, engine="z3")[1]


def test_a_waypoint_whose_disc_leaves_the_workspace_is_named():
    path = parse_path("[[0.5, 0.5], [6.5, 0.5], [6.5, 4.5], [4.5, 4.5]]")
    _, text = feedback(EASY_DISC, path)
    assert "Workspace: at waypoint 2 (6.5, 0.5) the robot is not inside the workspace" in text


def test_the_point_transcript_of_hints_has_no_clearance():
    point = get_problem("easy")
    hints, _ = feedback(point, parse_path("[[0.5, 0.5], [4.5, 4.5]]"))
    assert "clearance" not in json.dumps(hints_to_json(hints))


def test_a_disc_run_manifest_records_the_disc_templates_and_a_point_run_does_not():
    assert "disc_template_hash" not in build_manifest([get_problem("easy")], ("handcrafted",))
    manifest = build_manifest([EASY_DISC], ("handcrafted-r",), answer_format="json")
    assert manifest["disc_template_hash"] == template_hash("json", disc=True)


def test_a_disc_image_draws_band_and_swept_area_and_a_point_image_keeps_its_palette():
    point = render_map(get_problem("easy"), EASY_PATH)
    with Image.open(io.BytesIO(point.png)) as im:
        assert len(im.getpalette()) == 3 * len(PALETTE)
    disc = render_map(EASY_DISC, EASY_PATH)
    with Image.open(io.BytesIO(disc.png)) as im:
        used = {DISC_PALETTE[i] for _, i in im.getcolors()}
    assert DISC_PALETTE[8] in used and DISC_PALETTE[9] in used  # band and swept disc
    bare = render_map(EASY_DISC)
    with Image.open(io.BytesIO(bare.png)) as im:
        assert DISC_PALETTE[9] not in {DISC_PALETTE[i] for _, i in im.getcolors()}


def test_a_disc_that_fits_nowhere_gets_the_slice_lines_without_points():
    problem = get_problem("rand-k1-00")  # workspace [-2, 22]^2: 24 wide
    disc = replace(problem, radius=F(13))
    hint = free_space_hint(disc, 3)
    point_lines = free_space_hint(problem, 3).lines
    assert [line.value for line in hint.lines] == [line.value for line in point_lines]
    assert any(line.points for line in point_lines)
    assert all(line.points == () for line in hint.lines)


# --- known answers ------------------------------------------------------------------------

@pytest.mark.parametrize("clearance_sq, radius, expected", [
    (F(1, 4), F(1), "0.5"),
    (F(1, 16), F(1, 4), "0.25"),  # an exact touch prints the radius itself
    (F(624, 10000), F(1, 4), "0.2497"),  # sqrt = 0.24979..., rounded down
    (F(62499, 10**6), F(1, 4), "0.2499"),  # sqrt = 0.2499979...: never printed as 0.25
    (F(1, 2), F(1), "0.7071"),
    (F("0.12349") ** 2, F("0.12349"), "0.12349"),  # a touch at a 5-decimal radius
    (F(1, 10**10), F(1), "0.00001"),  # more places while 4 would show 0
    (F(1, 10**18), F(1), "0"),  # at most 8 places: below 10^-8 it shows 0
])
def test_disc_clearance_never_prints_the_radius_for_a_near_miss(clearance_sq, radius, expected):
    assert clearance_shown(clearance_sq, radius) == F(expected)


# --- properties ---------------------------------------------------------------------------

@given(problems(max_obstacles=4), st.sampled_from([F("0.1"), F("0.25"), F("0.5"), F(1)]),
       st.integers(1, 4))
def test_every_free_space_point_fits_the_whole_disc(problem, radius, slices):
    from benchmark.errors import PlannerError
    from benchmark.inflation import point_robot_problem

    disc = replace(problem, radius=radius)
    hint = free_space_hint(disc, slices)
    # The hint's points are the grown problem's free points, unfiltered: the exact check the
    # hint applies afterwards must remove none of them (the grown polygons are sound).
    try:
        grown = free_space_hint(point_robot_problem(disc, workspace_check=True), slices)
    except PlannerError:  # the disc fits nowhere: no point on any slice
        assert all(not line.points for line in hint.lines)
        return
    assert hint == grown
    for line in hint.lines:
        for p in line.points:
            verdict = check_path(disc, (p,))  # the whole disc fits here
            assert not verdict.collisions and not verdict.outside_workspace, (p, radius)
            point = check_path(problem, (p,))  # so the point fits too: never more free space
            assert not point.collisions and not point.outside_workspace, p
    point_lines = free_space_hint(problem, slices).lines
    assert [line.value for line in hint.lines] == [line.value for line in point_lines]
