"""Options shared by several commands, so they are spelled and documented once."""

from __future__ import annotations

from typing import Any

import click

from benchmark.checker import ENGINES

engine_option = click.option(
    "--engine",
    type=click.Choice(ENGINES),
    default="exact",
    show_default=True,
    help="exact: scaled-integer geometry; z3: the paper's SMT encoding. Same verdicts.",
)
no_workspace_option = click.option(
    "--no-workspace",
    "no_workspace",
    is_flag=True,
    help="Do not check that waypoints stay inside the workspace (the paper's framework never "
    "did; Maze and Scots can then be walked around outside their walls).",
)
json_option = click.option("--json", "as_json", is_flag=True, help="Print JSON.")


def _radius_value(_ctx: click.Context, _param: click.Parameter, value: str | None) -> Any:
    if value is None:
        return None
    from benchmark.errors import ProblemFileError
    from benchmark.problems.io import radius_of

    try:
        return radius_of(value, "--radius")
    except ProblemFileError as exc:
        raise click.BadParameter(str(exc).removeprefix("--radius: ")) from None


radius_option = click.option(
    "--radius", type=str, default=None, callback=_radius_value, metavar="R",
    help="Check for a disc robot of radius R (an exact decimal >= 0) instead of the problem's "
    "own radius (0, a point, unless the problem file says otherwise): an experiment's "
    "override (docs/checker.md, 'A robot with a body').")


def run_options(func):  # type: ignore[no-untyped-def]
    """The run-configuration flags shared by `run` and (later) `record`."""
    from benchmark.problems.model import SUITES
    from benchmark.runs.config import ANSWER_FORMATS, PROTOCOLS, STRUCTURED_DIALECTS

    options = [
        click.option("--model", default="baseline:greedy", show_default=True,
                     help="PROVIDER:MODEL, e.g. baseline:oracle."),
        click.option("--suite", "suites", multiple=True, type=click.Choice(SUITES),
                     help="A shipped suite (repeatable)."),
        click.option("--problem", "problems", multiple=True,
                     help="A problem id or .json file (repeatable)."),
        click.option("--trials", type=int, default=None,
                     help="Trials per problem [default: handcrafted 10, random suites 1]."),
        click.option("--max-feedback", type=int, default=None,
                     help="Feedback rounds per episode [default: handcrafted 20, random 5]."),
        click.option("--hints", default="collision", show_default=True,
                     help="Preset none|collision|text|all, or a comma list of "
                     "collision,free_space,prefix,image."),
        click.option("--free-space-slices", type=int, default=3, show_default=True,
                     help="Slices for the free-space hint."),
        click.option("--protocol", type=click.Choice(PROTOCOLS), default="paper",
                     show_default=True,
                     help="paper: every prompt self-contained; chat: a multi-turn conversation."),
        click.option("--answer-format", type=click.Choice(ANSWER_FORMATS), default="text",
                     show_default=True,
                     help="text: a new_path = [...] line after free reasoning (the paper's); "
                     "json: one JSON object, asked for through the provider's structured-output "
                     "mode."),
        click.option("--structured-dialect", type=click.Choice(STRUCTURED_DIALECTS),
                     default=None,
                     help="With --answer-format json and openai:MODEL, the response_format "
                     "form the server takes: openai (json_schema, the default) or llama-cpp "
                     "(json_object + schema)."),
        engine_option,
        no_workspace_option,
        click.option("--temperature", type=float, default=None,
                     help="Sent only when set (the paper left provider defaults)."),
        click.option("--max-tokens", type=int, default=None, help="Sent only when set."),
        click.option("--seed", type=int, default=None,
                     help="Per-episode seeds are a hash of (seed, problem, trial)."),
        click.option("--base-url", default=None,
                     help="For openai:MODEL, an OpenAI-compatible server, e.g. "
                     "http://127.0.0.1:8765/v1 (Ollama, vLLM, llama.cpp, serve-baseline). It "
                     "gets a dummy key unless --api-key-env names one."),
        click.option("--api-key-env", "api_key_env", default=None, metavar="NAME",
                     help="Send the key in environment variable NAME (the only way a real key "
                     "reaches a --base-url; without --base-url the provider's usual variable "
                     "is read)."),
    ]
    for option in reversed(options):
        func = option(func)
    return func


def config_from_options(model, suites, problems, trials, max_feedback, hints,  # type: ignore[no-untyped-def]
                        free_space_slices, protocol, engine, no_workspace, temperature,
                        max_tokens, seed, base_url=None, api_key_env=None,
                        answer_format="text", structured_dialect=None, **extra):
    """Build the typed RunConfig from the shared flags (`--api-key-env` is not part of it: it
    says where the key comes from, which changes nothing that is recorded)."""
    from benchmark.runs.config import RunConfig, parse_hints

    preset, kinds = parse_hints(hints)
    return RunConfig(model=model, suites=tuple(suites), problems=tuple(problems), trials=trials,
                     max_feedback=max_feedback, hints=kinds, preset=preset,
                     free_space_slices=free_space_slices, protocol=protocol, engine=engine,
                     workspace_check=not no_workspace, temperature=temperature,
                     max_tokens=max_tokens, seed=seed, base_url=base_url,
                     answer_format=answer_format, structured_dialect=structured_dialect, **extra)
