"""Tracks: which runs may be ranked against each other.

A track is one suite (with the hash of its problems) plus every setting that can change a score
on it: trials and the feedback cap for that suite, the workspace check, the free-space slices,
the protocol, the answer format (and structured-output dialect), the temperature, max tokens,
and `benchmark_version`. The seed and the engine are not track keys (the engines give identical
verdicts; a seed changes no setting). The hint preset and the model are what a track compares.

The **standard track** of a suite is hintbench's defaults: the paper's suites, trials and caps
(handcrafted 10 trials x 20 feedback rounds, the random suites 1 x 5), plus what hintbench adds
(the workspace checked, 3 free-space slices), the paper protocol,
text answers, temperature and max tokens left to the provider (unset), and this
`benchmark_version`. Every other combination is a "custom settings" track, labelled with what
differs from the standard one.

A run that covers two suites is in two tracks, one per suite.

Reference rows: the in-process baselines and `serve-baseline`'s models (oracle, greedy,
straight, random) are reference points, not competitors. They are shown in every track whose
problems, trials, cap and workspace setting match theirs (their sampling settings change
nothing), and are never ranked. A fine-tuned or aliased model name counts as a model unless the
id the server reported is a baseline's.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from benchmark import BENCHMARK_VERSION
from benchmark.problems.model import SUITES
from benchmark.problems.suites import suite_hash, suite_ids
from benchmark.runs.config import SUITE_DEFAULTS

__all__ = ["STANDARD", "Track", "differences", "is_reference", "short_differences", "standard_track",
           "track_name", "track_of"]

# Keys in the order differences are shown, with how to print them.
FIELDS = ("problems", "trials", "max_feedback", "workspace_check", "free_space_slices",
          "protocol", "answer_format", "structured_dialect", "temperature", "max_tokens",
          "benchmark_version")
LABELS = {"trials": "trials", "max_feedback": "feedback cap", "workspace_check": "workspace check",
          "free_space_slices": "free-space slices", "protocol": "protocol",
          "answer_format": "answers", "structured_dialect": "structured dialect",
          "temperature": "temperature", "max_tokens": "max tokens",
          "benchmark_version": "benchmark_version", "problems": "problems",
          "radius": "robot radius"}
# A disc robot's track (issue 31) also carries the radii of its problems, as "0.1,0.25,...":
# only then, so a point robot's track, its key and its pages are what they were.
DISC_FIELDS = ("radius",)
# The settings a reference row must share with a track to be shown in it.
REFERENCE_KEYS = ("suite", "problems", "trials", "max_feedback", "workspace_check",
                  "benchmark_version", "radius")
BASELINE_MODEL_IDS = frozenset({"baseline-straight", "baseline-greedy", "baseline-oracle",
                                "baseline-random"})
STANDARD: dict[str, Any] = {"workspace_check": True, "free_space_slices": 3, "protocol": "paper",
                            "answer_format": "text", "structured_dialect": None,
                            "temperature": None, "max_tokens": None}


@dataclass(frozen=True)
class Track:
    """One track's key: `suite` and the settings of FIELDS."""

    suite: str
    settings: tuple[tuple[str, Any], ...]  # (field, value) for FIELDS, in order

    def get(self, name: str) -> Any:
        return dict(self.settings).get(name)

    @property
    def key(self) -> str:
        """A stable, file-name-safe id: the suite, then a short hash of the settings."""
        import hashlib
        import json

        digest = hashlib.sha256(json.dumps(self.settings, sort_keys=True, default=str)
                                .encode("utf-8")).hexdigest()[:10]
        return f"{self.suite}-{digest}"

    def to_json(self) -> dict[str, Any]:
        return {"suite": self.suite, **dict(self.settings)}


def problems_key(suite_hash: str | None, problem_ids: Sequence[str]) -> str:
    """Which problems a run's episodes of a suite ran: the suite's file hash at recording time
    and the ids actually run (a run of two random problems is not a run of the random suite)."""
    import hashlib

    text = f"{suite_hash}\n" + "\n".join(sorted(set(problem_ids)))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def shipped_problems_key(suite: str) -> str | None:
    """The problems key of a whole shipped suite as this hintbench ships it (None for a suite
    that is not shipped)."""

    if suite not in SUITES:
        return None
    return problems_key(suite_hash(suite), suite_ids(suite))


def standard_track(suite: str, problems: str | None = None) -> Track:
    """hintbench's defaults for `suite` (see the module docstring), on the whole shipped suite
    (or, for a suite hintbench does not ship, on the problems given)."""
    trials, cap = SUITE_DEFAULTS.get(suite, (1, 5))
    values = {"problems": shipped_problems_key(suite) or problems, "trials": trials,
              "max_feedback": cap, **STANDARD, "benchmark_version": BENCHMARK_VERSION}
    radius = shipped_radii(suite)
    return Track(suite, tuple((k, values[k]) for k in FIELDS) + _radius_setting(radius))


def radii_text(radii: Sequence[str]) -> str:
    """Distinct non-zero radii (decimal strings), ascending by value, joined by commas."""
    from fractions import Fraction

    return ",".join(sorted({r for r in radii if r and Fraction(r)}, key=Fraction))


def shipped_radii(suite: str) -> str:
    """The radii of a shipped suite's problems ("" for a point robot's or an unknown suite)."""
    from benchmark.geometry.numbers import format_decimal
    from benchmark.problems.suites import load_suite

    if suite not in SUITES:
        return ""
    return radii_text([format_decimal(p.radius) for p in load_suite(suite)])


def _radius_setting(radius: str) -> tuple[tuple[str, Any], ...]:
    return (("radius", radius),) if radius else ()


def track_of(config: Mapping[str, Any], manifest: Mapping[str, Any], suite: str,
             problem_ids: Sequence[str] = (), radii: Sequence[str] = ()) -> Track:
    """The track of a run's episodes of `suite` (`problem_ids`: the problems they ran;
    `radii`: their robots' radii, for a disc robot)."""
    defaults = SUITE_DEFAULTS.get(suite, (1, 5))
    trials = config.get("trials")
    cap = config.get("max_feedback")
    values = {
        "problems": problems_key((manifest.get("suites") or {}).get(suite), problem_ids),
        "trials": trials if trials is not None else defaults[0],
        "max_feedback": cap if cap is not None else defaults[1],
        "workspace_check": bool(config.get("workspace_check", True)),
        "free_space_slices": config.get("free_space_slices", 3),
        "protocol": config.get("protocol", "paper"),
        "answer_format": config.get("answer_format", "text"),
        "structured_dialect": config.get("structured_dialect"),
        "temperature": config.get("temperature"),
        "max_tokens": config.get("max_tokens"),
        "benchmark_version": str(manifest.get("benchmark_version")),
    }
    return Track(suite, tuple((k, values[k]) for k in FIELDS) + _radius_setting(radii_text(radii)))


def _shown(name: str, value: Any) -> str:
    if name == "workspace_check":
        return "on" if value else "off"
    if name == "problems":
        return "other problems (part of the suite, or other versions of its files)"
    if name == "radius":
        return value or "0 (a point)"
    if value is None:
        return "provider default"
    return str(value)


def _changed(track: Track, standard: Track) -> list[str]:
    """The settings (in FIELDS order) whose value differs from the standard track's."""
    return [name for name in FIELDS + DISC_FIELDS if track.get(name) != standard.get(name)]


def differences(track: Track, standard: Track) -> list[str]:
    """What a track changes from its suite's standard track, e.g. ["feedback cap 40 (standard
    20)", "workspace check off (standard on)"]."""
    return [_shown(name, track.get(name)) if name == "problems"
            else f"{LABELS[name]} {_shown(name, track.get(name))} (standard "
                 f"{_shown(name, standard.get(name))})"
            for name in _changed(track, standard)]


def short_differences(track: Track, standard: Track) -> list[str]:
    """What a track changes, without the standard values: ["temperature 0", "max tokens 256"]."""
    # The long wording of "problems" is in `differences`; a name keeps it short.
    return ["other problems" if name == "problems" else f"{LABELS[name]} "
            f"{_shown(name, track.get(name))}" for name in _changed(track, standard)]


def track_name(track: Track, standard: Track) -> str:
    """A track's name for people: "standard track", or what differs ("temperature 0, max
    tokens 256"); the hash in `Track.key` is only an anchor id."""
    return ", ".join(short_differences(track, standard)) or "standard track"


def is_reference(config: Mapping[str, Any], recording: Mapping[str, Any] | None) -> bool:
    """A baseline: in-process (`baseline:*`), or served by serve-baseline under a baseline id
    (the id sent, or every id the server reported)."""
    model = str(config.get("model", ""))
    provider, _, name = model.partition(":")
    if provider == "baseline":
        return True
    reported: Sequence[str] = (recording or {}).get("models_reported") or []
    sent = (recording or {}).get("model_sent") or name
    if reported:
        return all(str(m) in BASELINE_MODEL_IDS for m in reported)
    return str(sent) in BASELINE_MODEL_IDS


def reference_matches(track: Track, reference: Track) -> bool:
    """Whether a reference row of track `reference` is shown in `track`."""
    if track.suite != reference.suite:
        return False
    return all(track.get(k) == reference.get(k) for k in REFERENCE_KEYS if k != "suite")
