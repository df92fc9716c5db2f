"""One episode of the closed hint loop: propose -> check -> hint -> propose ...

    initial prompt --model--> response --parse--> path --check--> verdict
          ^                                                          |
          +---- feedback prompt <--render-- hints <------------------+

Proposal 1 answers the initial prompt. After each invalid proposal, while fewer than
`max_feedback` feedback rounds are used, feedback is sent and the next proposal read. Success at
proposal k gives N = k. A parse failure counts as a proposal and triggers the format hint.
Everything here is pure except `model.complete`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from benchmark.checker import check_path
from benchmark.checker.verdict import Verdict
from benchmark.geometry.decimal_text import decimal_text
from benchmark.geometry.polygon import Point
from benchmark.hints.bundle import build_hints, hints_to_json
from benchmark.problems.model import Problem
from benchmark.prompts.answer_formats import parse_answer
from benchmark.prompts.parser import ParseError
from benchmark.prompts.render import render_feedback, render_initial
from benchmark.providers.base import (
    ImagePart,
    Message,
    Model,
    ModelReply,
    ModelRequest,
    ProviderError,
)
from benchmark.runs.config import RunConfig

CUT_OFF_REASON = ("the answer reached the token limit before it was complete; give the JSON "
                  "object alone, without anything before it")


@dataclass(frozen=True)
class Episode:
    """The transcript (JSON-ready) and the summary that run.json keeps."""

    transcript: dict[str, Any]
    summary: dict[str, Any]


def euclidean_length(path: tuple[Point, ...]) -> float:
    """Euclidean length with IEEE basic operations only (the same on every platform)."""
    total = 0.0
    for (x0, y0), (x1, y1) in zip(path, path[1:], strict=False):
        dx, dy = float(x1 - x0), float(y1 - y0)
        total += math.sqrt(dx * dx + dy * dy)
    return total


def _oracle_length(problem: Problem) -> float | None:
    """The oracle's shortest length from the problem file, when it holds a usable one."""
    raw = (problem.difficulty or {}).get("oracle_length")
    try:
        value = Fraction(str(raw)) if raw is not None else None
    except (ValueError, ZeroDivisionError):
        return None  # a user's problem file may carry anything here: no ratio then
    return float(value) if value is not None and value > 0 else None


def _image(problem: Problem, path: tuple[Point, ...] | None) -> ImagePart:
    # Deferred for start-up cost: Pillow, only for a preset with image hints.
    from benchmark.hints.image import render_map

    img = render_map(problem, path)
    return ImagePart(img.png, img.digest, img.width, img.height)


def _message_json(m: Message) -> dict[str, Any]:
    return {
        "role": m.role,
        "text": m.text,
        "images": [{"digest": i.digest, "width": i.width, "height": i.height} for i in m.images],
    }


def _pts(path: tuple[Point, ...]) -> list[list[str]]:
    return [[decimal_text(x), decimal_text(y)] for x, y in path]


def failure_reasons(verdict: Verdict | None) -> list[str]:
    """Why the last proposal of a failed episode failed: start, goal, collision, workspace, format."""
    if verdict is None:
        return ["format"]
    reasons = []
    if not verdict.starts_in_init:
        reasons.append("start")
    if not verdict.ends_in_goal:
        reasons.append("goal")
    if verdict.collisions:
        reasons.append("collision")
    if verdict.outside_workspace:
        reasons.append("workspace")
    return reasons


def run_episode(problem: Problem, config: RunConfig, model: Model, trial: int) -> Episode:
    """Run one episode of `model` on `problem` (trial index `trial`, 0-based)."""
    max_feedback = config.max_feedback_for(problem.suite)
    cap = 1 + max_feedback
    workspace = config.workspace_check
    with_image = "image" in config.hints and model.accepts_images
    seed = config.episode_seed(problem.id, trial)

    answer_format = config.answer_format
    text = render_initial(problem, workspace=workspace, image=with_image,
                          answer_format=answer_format)
    user = Message("user", text, (_image(problem, None),) if with_image else ())
    history: list[Message] = []
    turns: list[dict[str, Any]] = []
    outcome = "failure"
    success_path: tuple[Point, ...] | None = None
    last_verdict: Verdict | None = None
    format_errors = 0
    tokens_prompt = tokens_completion = 0
    tokens_reported = False
    error_message = None

    for k in range(1, cap + 1):
        messages = (*history, user) if config.protocol == "chat" else (user,)
        request = ModelRequest(messages, config.temperature, config.max_tokens, seed, trial,
                               answer_format, config.structured_dialect)
        turn: dict[str, Any] = {
            "proposal": k,
            "prompt": _message_json(user),
            "history_messages": len(history) if config.protocol == "chat" else 0,
        }
        try:
            reply: ModelReply = model.complete(request)
        except ProviderError as exc:
            outcome = "error"
            error_message = str(exc)
            turn.update(response=None, error=error_message)
            turns.append(turn)
            break
        if reply.usage:
            tokens_reported = True
            tokens_prompt += int(reply.usage.get("prompt", 0))
            tokens_completion += int(reply.usage.get("completion", 0))
        turn.update(response=reply.text, usage=reply.usage, latency_s=reply.latency_s,
                    model_reported=reply.model_reported)
        path: tuple[Point, ...] | None
        try:
            if answer_format == "json" and reply.extra.get("cut_off"):
                # The provider says it stopped at max_tokens: a structured answer is then
                # incomplete even where what arrived still parses (a tool call's partial input).
                raise ParseError(CUT_OFF_REASON)
            path = parse_answer(reply.text, answer_format)
            parse_error = None
        except ParseError as exc:
            path, parse_error = None, exc.reason
            format_errors += 1
        verdict = None
        if path is not None:
            verdict = check_path(problem, path, engine=config.engine, workspace_check=workspace)
        last_verdict = verdict
        turn.update(
            parsed=_pts(path) if path is not None else None,
            parse_error=parse_error,
            verdict=verdict.to_json() if verdict is not None else None,
        )
        if verdict is not None and verdict.valid:
            outcome = "success"
            success_path = path
            turn["feedback"] = None
            turns.append(turn)
            break
        if k == cap:
            turn["feedback"] = None
            turns.append(turn)
            break
        hints = build_hints(problem, config.hints, config.free_space_slices, path, verdict,
                            parse_error)
        turn["feedback"] = hints_to_json(hints)
        turns.append(turn)
        feedback = render_feedback(problem, hints, workspace=workspace, image=with_image,
                                   self_contained=config.protocol == "paper",
                                   answer_format=answer_format)
        images = (_image(problem, path),) if with_image else ()
        history.extend([user, Message("assistant", reply.text,
                                      call_id=reply.extra.get("call_id"))])
        user = Message("user", feedback, images)

    n_proposals = len(turns) if outcome != "error" else len(turns) - 1
    summary: dict[str, Any] = {
        "problem": problem.id,
        "suite": problem.suite,
        "n_obstacles": problem.n_obstacles,
        "trial": trial,
        "seed": seed,
        "outcome": outcome,
        "cap": cap,
        "n_proposals": n_proposals,
        "N": None,
        "PL": None,
        "waypoints": None,
        "path_length": None,
        "length_ratio": None,
        "format_errors": format_errors,
        "last_failure": failure_reasons(last_verdict) if outcome == "failure" else [],
        "tokens": ({"prompt": tokens_prompt, "completion": tokens_completion}
                   if tokens_reported else None),
    }
    if problem.radius:  # a disc robot's episode only: a point robot's summary is unchanged
        summary["radius"] = decimal_text(problem.radius)
    if success_path is not None:
        length = euclidean_length(success_path)
        summary.update(N=n_proposals, PL=max(1, len(success_path) - 1),
                       waypoints=len(success_path), path_length=f"{length:.6f}")
        oracle = _oracle_length(problem)
        if oracle is not None:
            summary["length_ratio"] = round(length / oracle, 6)
    transcript = {
        "schema_version": 1,
        "problem": problem.id,
        "suite": problem.suite,
        "trial": trial,
        "seed": seed,
        "model": config.model,
        "outcome": outcome,
        "error": error_message,
        "summary": summary,
        "turns": turns,
    }
    return Episode(transcript, summary)
