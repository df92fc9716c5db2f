"""The episode page: the map with every proposal, then each turn, told from the transcript.

A turn k shows, in this order: what its prompt told the model (the hints built from turn k-1's
verdict; nothing for the initial prompt), the full prompt in a collapsed `<details>`, the
response, the parsed path (or the parse error), the verdict with its map (colliding segments
highlighted), and the image hint when the prompt carried one.

Every string taken from a transcript goes to the template as plain text, which autoescapes it:
responses, parse errors, reported model ids and provider errors are all model- or
server-written. Only `svg.map_svg` output (numbers and fixed class names) is `Markup`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction
from typing import Any

from benchmark.problems.model import Problem
from benchmark.site.contact import describe_contacts
from benchmark.site.formatting import coord
from benchmark.site.svg import exact_number, exact_path, map_svg

__all__ = ["describe_hints", "describe_verdict", "episode_context", "path_text"]

ImageRef = Callable[[int, dict[str, Any]], str | None]


def _p(point: Sequence[Any]) -> str:
    return f"({point[0]}, {point[1]})"


def path_text(path: Sequence[Sequence[Any]] | None) -> str:
    """A path as the prompts write it: [(x1, y1), (x2, y2), ...]."""
    if path is None:
        return "-"
    return "[" + ", ".join(_p(p) for p in path) + "]"


def describe_hints(feedback: dict[str, Any] | None) -> list[str]:
    """The hints of one feedback prompt as short lines (numbers 1-based, as sent)."""
    if not feedback:
        return []
    lines = []
    if feedback.get("parse_error"):
        lines.append(f"Format: the answer could not be read: {feedback['parse_error']}")
    c = feedback.get("collision")
    if c:
        lines.append("Start: " + ("in the start set" if c.get("starts_in_init")
                                  else "the first waypoint is not in the start set"))
        lines.append("Goal: " + ("in the goal set" if c.get("ends_in_goal")
                                 else "the last waypoint is not in the goal set"))
        for s in c.get("segments") or []:
            hits = ", ".join(f"obstacle {h['obstacle']} at {_p(h['contact'])}"
                             for h in s.get("hits") or [])
            lines.append(f"Collision: segment {s['segment']} hits {hits}")
        for w in c.get("outside_workspace") or []:
            lines.append(f"Workspace: waypoint {w} is outside the workspace")
    if feedback.get("prefix") is not None:
        prefix = feedback["prefix"]
        lines.append("Correct prefix: " + (path_text(prefix) if prefix
                                           else "empty (the first waypoint already fails)"))
    fs = feedback.get("free_space")
    if fs:
        for line in fs.get("lines") or []:
            pts = ", ".join(_p(p) for p in line.get("points") or [])
            lines.append(f"Free space on {fs.get('axis')} = {line.get('value')}: {pts or 'none'}")
    if feedback.get("image_has_path") is not None and feedback.get("image_has_path"):
        lines.append("Image: the map with the previous path")
    return lines


def describe_verdict(verdict: dict[str, Any] | None, parse_error: str | None) -> list[str]:
    """The checker's verdict as short lines (segments, waypoints and obstacles 1-based)."""
    if verdict is None:
        return [f"Not checked: the response could not be parsed ({parse_error})"
                if parse_error else "Not checked"]
    if verdict.get("valid"):
        return ["Valid: starts in the start set, ends in the goal set, no collision"
                + (", inside the workspace" if verdict.get("workspace_check") else "")]
    lines = []
    if not verdict.get("starts_in_init"):
        lines.append("The first waypoint is not in the start set")
    if not verdict.get("ends_in_goal"):
        lines.append("The last waypoint is not in the goal set")
    for col in verdict.get("collisions") or []:
        obstacles = ", ".join(str(h["obstacle"] + 1) for h in col.get("hits") or [])
        lines.append(f"Segment {col['segment'] + 1} collides with obstacle(s) {obstacles}")
    for w in verdict.get("outside_workspace") or []:
        lines.append(f"Waypoint {w + 1} is outside the workspace")
    return lines or ["Invalid"]


def _witnesses(verdict: dict[str, Any] | None) -> list[tuple[Fraction, Fraction]]:
    out = []
    for col in (verdict or {}).get("collisions") or []:
        for h in col.get("hits") or []:
            out.append((exact_number(str(h["witness"][0])), exact_number(str(h["witness"][1]))))
    return out


def _disputed_contacts(problem: Problem | None, parsed: Sequence[Any] | None,
                       turn: dict[str, Any]) -> list[str]:
    """The contact kinds of a transcribed turn the framework accepted and the exact check
    (under its semantics) rejects; empty for every other turn."""
    loose = turn.get("verdict_framework_semantics")
    if turn.get("framework_verdict") != "success" or not isinstance(loose, dict) \
            or loose.get("valid"):
        return []
    return describe_contacts(problem, parsed, loose)


def episode_context(problem: Problem | None, transcript: dict[str, Any],
                    image_src: ImageRef) -> dict[str, Any]:
    """The template context of one episode's turns and map.

    `image_src(turn_index, image)` returns the page-relative URL of an image hint's PNG, or
    None when it cannot be shown.
    """
    turns_raw = transcript.get("turns") or []
    proposals = [exact_path(t.get("parsed")) for t in turns_raw if "parsed" in t]
    success = transcript.get("outcome") == "success"
    overview = (map_svg(problem, proposals=proposals, success=success, css_class="map big",
                        label=f"every proposal on {problem.name}") if problem else None)
    turns = []
    previous_feedback = None
    for index, t in enumerate(turns_raw):
        parsed = exact_path(t.get("parsed"))
        verdict = t.get("verdict")
        highlight = [c["segment"] for c in (verdict or {}).get("collisions") or []]
        turn_map = None
        if problem is not None and parsed:
            turn_map = map_svg(problem, proposals=[parsed], highlight=highlight,
                               contacts=_witnesses(verdict),
                               outside=(verdict or {}).get("outside_workspace") or [],
                               css_class="map small", label=f"proposal {t.get('proposal')}")
        prompt = t.get("prompt") or {}
        images = []
        for image in prompt.get("images") or []:
            images.append({"digest": image.get("digest", ""), "src": image_src(index, image),
                           "width": image.get("width"), "height": image.get("height")})
        usage = t.get("usage") or {}
        turns.append({
            "proposal": t.get("proposal"),
            "hints": describe_hints(previous_feedback),
            "initial": index == 0,
            "prompt_text": prompt.get("text", ""),
            "history_messages": t.get("history_messages") or 0,
            "images": images,
            "response": t.get("response"),
            "error": t.get("error"),
            "parsed": path_text(t.get("parsed")) if t.get("parsed") is not None else None,
            "n_waypoints": len(t["parsed"]) if t.get("parsed") is not None else 0,
            "parse_error": t.get("parse_error"),
            "verdict_lines": describe_verdict(verdict, t.get("parse_error")),
            "valid": bool(verdict and verdict.get("valid")),
            "map": turn_map,
            "model_reported": t.get("model_reported"),
            "usage": (f"{usage.get('prompt', 0)} prompt + {usage.get('completion', 0)} "
                      "completion tokens") if usage else None,
            "latency": coord(Fraction(str(t["latency_s"])), 2) + " s"
            if t.get("latency_s") is not None else None,
            # A transcribed run (the paper's own): what its framework said of this proposal,
            # and the exact verdict under its semantics (the workspace not checked).
            "framework_verdict": t.get("framework_verdict"),
            "framework_semantics_lines": describe_verdict(t["verdict_framework_semantics"], None)
            if t.get("verdict_framework_semantics") else None,
            "contact_lines": _disputed_contacts(problem, parsed, t),
        })
        previous_feedback = t.get("feedback")
    return {"overview": overview, "turns": turns, "transcribed": transcript.get("kind") ==
            "transcribed", "n_drawn": sum(1 for p in proposals if p)}
