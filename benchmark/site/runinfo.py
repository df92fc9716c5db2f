"""What the site knows about one run: its identity, status, stats, episodes and transcripts."""

from __future__ import annotations

import hashlib
import json
import shlex
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property
from pathlib import Path
from typing import Any

from benchmark.errors import HintbenchError
from benchmark.finetune.template_share import TemplateShare, first_proposals, template_share
from benchmark.jsonio import JsonDepthError, loads_json
from benchmark.problems.io import load_problem
from benchmark.problems.model import ID_PATTERN, Problem
from benchmark.problems.suites import get_problem
from benchmark.recording.preflight import is_loopback_host
from benchmark.runs import inference
from benchmark.runs.metrics import aggregate
from benchmark.site.collect import RunSource
from benchmark.site.formatting import slug as make_slug
from benchmark.site.one_denominator import scored_episodes
from benchmark.site.tracks import Track, is_reference, track_of

SUITE_ORDER = ("handcrafted", "random", "paper-random", "handcrafted-r", "random-r")

__all__ = ["SiteRun", "site_runs", "load_problem_for", "reproduce_command", "reproduce_download"]


@dataclass
class SiteRun:
    id: str  # the site id: the run id of a recorded run, the folder name of a run directory
    source: RunSource
    config: dict[str, Any]
    manifest: dict[str, Any]
    recording: dict[str, Any] | None
    episodes: list[dict[str, Any]]  # summaries, in the run's order
    results: dict[str, Any]
    tie_group: str | None = None
    comparable_set: str | None = None
    _transcripts: dict[tuple[str, int], dict[str, Any] | None] = field(default_factory=dict,
                                                                       repr=False)

    # --- identity ---------------------------------------------------------------------------
    @property
    def status(self) -> str:
        return self.source.status

    @property
    def provider(self) -> str:
        """The PROVIDER part of PROVIDER:MODEL: which SDK (or in-process baseline) was used."""
        return str(self.config.get("model", "")).partition(":")[0]

    @property
    def served_by(self) -> str:
        """Who served the model, in words ("baseline", "serve-baseline (loopback)", "OpenAI",
        "local server (loopback)" ...), from the recorded base URL and model ids."""
        if self.provider == "baseline":
            return "baseline (in-process)"
        if self.source.kind == "transcribed":
            return "the paper's framework (its own stored run)"
        if self.recording and self.recording.get("served_by"):
            return str(self.recording["served_by"])
        host = self.host
        known = {"api.openai.com": "OpenAI", "api.anthropic.com": "Anthropic",
                 "generativelanguage.googleapis.com": "Google"}
        if host in known:
            return known[host]
        if self.is_loopback:
            return "serve-baseline (loopback)" if self.is_reference or any(
                str(m).startswith("ft:") for m in (self.recording or {}).get("models_reported")
                or []) else "local server (loopback)"
        return host or "unknown"

    @property
    def host(self) -> str:
        """The host of the recorded (or configured) base URL; "" where there is none (the
        SDK's own endpoint, or an in-process baseline)."""
        from urllib.parse import urlsplit

        url = str((self.recording or {}).get("base_url") or self.config.get("base_url") or "")
        try:
            return (urlsplit(url).hostname or "") if url else ""
        except ValueError:  # a malformed URL in a submitted run.json names no host
            return ""

    @property
    def is_loopback(self) -> bool:
        """Served from this machine (127.0.0.1, localhost, ::1): a local model or a baseline."""
        return is_loopback_host(self.host)

    @property
    def weights(self) -> dict[str, Any] | None:
        """The served weights file `record --weights` described ({"file", "size_bytes",
        "sha256"}), or None where the recording names none (every run recorded before it)."""
        w = (self.recording or {}).get("weights")
        if isinstance(w, dict) and isinstance(w.get("sha256"), str) and w["sha256"]:
            return w
        return None

    @property
    def weights_sha256(self) -> str | None:
        return str(self.weights["sha256"]) if self.weights else None

    @property
    def model_key(self) -> str:
        """What the site treats as one model: the alias, plus the weights' digest where the
        recording has one, so two builds served under one alias are never paired (issue 30
        item 16). A run without a digest keeps its alias alone."""
        digest = self.weights_sha256
        return f"{self.model}@sha256:{digest}" if digest else self.model

    @property
    def model_label(self) -> str:
        """The model for people: the alias, and the digest's first 12 hex digits if any."""
        digest = self.weights_sha256
        return f"{self.model} ({digest[:12]})" if digest else self.model

    @cached_property
    def is_reference(self) -> bool:
        """A baseline (see `tracks.is_reference`): a reference row, never ranked."""
        return is_reference(self.config, self.recording)

    @cached_property
    def content_hash(self) -> str:
        """The run's content hash: the recorded run's hash, or the sha256 of a run
        directory's run.json. Seeds every resampling of this run."""
        if self.source.run_hash:
            return self.source.run_hash
        text = json.dumps(self.source.doc, sort_keys=True, ensure_ascii=False)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    @cached_property
    def seed(self) -> int:
        return inference.seed_from(self.content_hash)

    def episodes_of(self, problem: str) -> list[dict[str, Any]]:
        """The run's episodes of one problem, in the run's order."""
        return self._by_problem.get(problem, [])

    @cached_property
    def _by_problem(self) -> dict[str, list[dict[str, Any]]]:
        # Every problem page asks every run: one pass here, not one per problem.
        out: dict[str, list[dict[str, Any]]] = {}
        for e in self.episodes:
            pid = e.get("problem")
            if isinstance(pid, str):  # a problem's id is text: nothing else can match one
                out.setdefault(pid, []).append(e)
        return out

    # --- problem-level statistics (benchmark.runs.inference) ----------------------------------
    @cached_property
    def rates(self) -> dict[str, dict[str, Fraction]]:
        """suite -> problem -> success rate over its non-error trials."""
        return inference.problem_rates(self.episodes)

    @property
    def suite_names(self) -> list[str]:
        """The suites of the run's episodes, handcrafted, random, paper-random, then others."""
        present = {str(e.get("suite")) for e in self.episodes}
        return sorted(present, key=lambda x: (SUITE_ORDER.index(x) if x in SUITE_ORDER
                                              else len(SUITE_ORDER), x))

    def track(self, suite: str) -> Track:
        ids = [str(e.get("problem")) for e in self.episodes if e.get("suite") == suite]
        radii = [str(e["radius"]) for e in self.episodes
                 if e.get("suite") == suite and e.get("radius")]
        return track_of(self.config, self.manifest, suite, ids, radii)

    @property
    def error_episodes(self) -> int:
        return sum(1 for e in self.episodes if e.get("outcome") == "error")

    def suite_score(self, suite: str) -> Fraction | None:
        return inference.score({suite: self.rates.get(suite, {})})

    def suite_interval(self, suite: str) -> inference.Interval | None:
        return inference.score_interval({suite: self.rates.get(suite, {})},
                                        inference.seed_from(self.content_hash, suite))

    @cached_property
    def spl(self) -> dict[str, dict[str, Fraction] | None]:
        """suite -> problem -> mean SPL over its non-error trials (None: SPL unknown)."""
        return inference.problem_spl(self.episodes)

    def suite_spl(self, suite: str) -> Fraction | None:
        """The suite's SPL: the mean over its problems, as S% is (None when unknown)."""
        values = self.spl.get(suite)
        return inference.score({suite: values}) if values else None

    def suite_spl_interval(self, suite: str) -> inference.Interval | None:
        """SPL's interval by S%'s bootstrap, with S%'s seed: the same resampled problems."""
        values = self.spl.get(suite)
        if not values:
            return None
        return inference.score_interval({suite: values},
                                        inference.seed_from(self.content_hash, suite))

    @cached_property
    def overall_score(self) -> Fraction | None:
        """The equal-weight mean of the suites' S%."""
        return inference.score(self.rates)

    @cached_property
    def overall_interval(self) -> inference.Interval | None:
        return inference.score_interval(self.rates, self.seed)

    @property
    def not_ranked_because(self) -> str | None:
        """Why the run gets no rank (None when it is ranked in its tracks)."""
        if self.is_reference:
            return "a reference baseline"
        if self.status == "failed":
            return "failed verification"
        if self.status != "verified":
            return {"local": "a local run (not recorded, so not verified)",
                    "transcribed": "a transcript, re-checked, not a replay"}.get(
                        self.status, f"status {self.status}")
        if self.error_episodes:
            return f"{self.error_episodes} error episode(s): resume the recording first"
        return None

    @property
    def model(self) -> str:
        """The model id sent (recorded runs) or the MODEL part of PROVIDER:MODEL."""
        if self.recording and self.recording.get("model_sent"):
            return str(self.recording["model_sent"])
        return str(self.config.get("model", "")).partition(":")[2]

    @property
    def preset(self) -> str:
        return str(self.config.get("preset", ""))

    @property
    def suites(self) -> list[str]:
        suites = [str(s) for s in self.config.get("suites") or []]
        if self.config.get("problems"):
            suites.append("problems")
        return suites

    @property
    def benchmark_version(self) -> str:
        return str(self.manifest.get("benchmark_version", ""))

    @property
    def date(self) -> str:
        return str(self.manifest.get("date", ""))

    @property
    def fine_tuned_on(self) -> Any:
        """The config's `fine_tuned_on` ({"dataset", "sha256"} from `record --fine-tuned-on`)."""
        return self.config.get("fine_tuned_on")

    @property
    def fine_tuned_label(self) -> str | None:
        ref = self.fine_tuned_on
        if not ref:
            return None
        if isinstance(ref, dict):
            return f"{ref.get('dataset')} (sha256 {str(ref.get('sha256'))[:12]})"
        return str(ref)

    @property
    def has_transcripts(self) -> bool:
        return self.source.run_dir is not None

    # --- episodes ---------------------------------------------------------------------------
    def transcript(self, problem: str, trial: int) -> dict[str, Any] | None:
        key = (problem, trial)
        if key not in self._transcripts:
            self._transcripts[key] = None
            # A damaged run.json's id could climb out of the run ("../.."): only a problem id
            # (the problem files' own pattern) and a plain trial number ever name a file.
            safe = (isinstance(problem, str) and bool(ID_PATTERN.match(problem))
                    and isinstance(trial, int) and not isinstance(trial, bool) and trial >= 0)
            if self.source.run_dir is not None and safe:
                path = self.source.run_dir / "episodes" / problem / f"trial-{trial}.json"
                if not _is_own_file(self.source.run_dir, path):
                    return None  # a symbolic link (or anything but a plain file) is not read
                try:
                    data = loads_json(path.read_text(encoding="utf-8"), path)
                except (OSError, ValueError, JsonDepthError):
                    data = None
                self._transcripts[key] = data if isinstance(data, dict) else None
        return self._transcripts[key]

    def forget_transcript(self, problem: str, trial: int) -> None:
        self._transcripts.pop((problem, trial), None)

    @cached_property
    def template_shares(self) -> dict[str, TemplateShare]:
        """suite -> the template share of its episodes' first proposals
        (`benchmark.finetune.template_share`), for a local model (served from loopback, not a
        baseline) with transcripts; {} for any other run. Computed once: each transcript is
        read, used and forgotten, so a long run never sits in memory."""
        if not self.is_loopback or self.is_reference or not self.has_transcripts:
            return {}
        answers: dict[str, list[Any]] = {}
        for e in self.episodes:
            pid, trial, suite = e.get("problem"), e.get("trial"), str(e.get("suite"))
            if not (isinstance(pid, str) and ID_PATTERN.match(pid) and isinstance(trial, int)
                    and not isinstance(trial, bool)):
                continue  # an id that cannot name a file names no transcript either
            transcript = self.transcript(pid, trial)
            self.forget_transcript(pid, trial)
            if transcript is None:
                continue
            try:
                first: list[Any] = list(first_proposals([transcript]))
            except HintbenchError:  # a damaged stored path is an answer nobody can read
                first = [None]
            answers.setdefault(suite, []).extend(first)
        return {suite: template_share(a) for suite, a in answers.items()}

    def image_file(self, digest: str) -> Path | None:
        """The recorded PNG of an image hint (recorded runs only)."""
        if self.source.kind != "recorded":
            return None
        p = self.source.path / "images" / f"{digest}.png"
        return p if _is_own_file(self.source.path, p) else None


def _is_own_file(root: Path, path: Path) -> bool:
    """A plain file inside `root`, reached without following any symbolic link."""
    current = path
    while True:
        if current.is_symlink():
            return False
        if current == root or current.parent == current:
            break
        current = current.parent
    return path.is_file()


def site_runs(sources: Sequence[RunSource]) -> list[SiteRun]:
    """One SiteRun per source, with unique, file-name-safe ids (a clash gets "-2", "-3"...).

    A recorded run's id is its folder's name, never what its run.json claims: verification
    requires the two to be equal, and a run that failed it must not take another run's slug."""
    runs: list[SiteRun] = []
    taken: set[str] = set()
    for s in sources:
        rec = s.doc.get("recording")
        base = make_slug(s.path.name)
        name, k = base, 1
        while name in taken:
            k += 1
            name = f"{base}-{k}"
        taken.add(name)
        episodes, results = list(s.doc.get("episodes") or []), dict(s.doc.get("results") or {})
        if s.kind == "transcribed":  # the index's one denominator, on every page
            try:
                scored = scored_episodes(episodes)
                episodes, results = scored, aggregate(scored)
            except HintbenchError:
                pass  # damaged summaries: the stored numbers stay, as for any other run
        runs.append(SiteRun(id=name, source=s, config=dict(s.doc.get("config") or {}),
                            manifest=dict(s.doc.get("manifest") or {}),
                            recording=rec if s.kind == "recorded" else None,
                            episodes=episodes, results=results))
    return runs


def load_problem_for(run: SiteRun, problem_id: str) -> Problem | None:
    """The problem an episode ran on: a shipped id, or a problem file the run carries."""

    try:
        return get_problem(problem_id)
    except HintbenchError:
        pass
    candidates = []
    if run.source.kind == "recorded":
        candidates.append(run.source.path / "problems" / f"{problem_id}.json")
    candidates += [Path(r) for r in run.config.get("problems") or [] if str(r).endswith(".json")]
    for c in candidates:
        try:
            p = load_problem(c)
        except (HintbenchError, OSError, ValueError):
            continue
        if p.id == problem_id:
            return p
    return None


def _run_flags(config: dict[str, Any]) -> list[str]:
    q = shlex.quote
    flags = [f"--model {q(str(config.get('model')))}"]
    flags += [f"--suite {q(str(s))}" for s in config.get("suites") or []]
    flags += [f"--problem {q(str(p))}" for p in config.get("problems") or []]
    hints = config.get("preset") or ",".join(config.get("hints") or [])
    flags.append(f"--hints {q(str(hints))}")
    for key, flag in (("trials", "--trials"), ("max_feedback", "--max-feedback"),
                      ("temperature", "--temperature"), ("max_tokens", "--max-tokens"),
                      ("seed", "--seed"), ("base_url", "--base-url")):
        if config.get(key) is not None:
            flags.append(f"{flag} {q(str(config[key]))}")
    if config.get("free_space_slices", 3) != 3:
        flags.append(f"--free-space-slices {config['free_space_slices']}")
    if config.get("protocol", "paper") != "paper":
        flags.append(f"--protocol {config['protocol']}")
    if config.get("engine", "exact") != "exact":
        flags.append(f"--engine {config['engine']}")
    if config.get("workspace_check") is False:
        flags.append("--no-workspace")
    return flags


PAPER_RUNS_FILE = "paper_runs_full.jsonl"
PAPER_RUNS_FROM = f"../shared/reference/{PAPER_RUNS_FILE} from the project's reference data"


def reproduce_download(run: SiteRun) -> dict[str, str] | None:
    """The file a run's reproduce command needs that no checkout holds: its name and where it
    comes from (a transcribed run's reference data); None where the command needs nothing."""
    if run.source.kind == "transcribed":
        return {"file": PAPER_RUNS_FILE, "source": PAPER_RUNS_FROM}
    return None


def reproduce_command(run: SiteRun) -> tuple[str, bool]:
    """(the command that reproduces the run, whether it runs offline)."""
    if run.source.kind == "transcribed":
        # The file is downloaded, not in a user's checkout: the command names it alone and
        # `reproduce_download` says where it comes from.
        return f"hintbench import-paper-runs --runs {PAPER_RUNS_FILE} --out transcribed", True
    if run.source.kind == "recorded":
        return f"hintbench replay {shlex.quote(run.source.shown_path)}", True
    flags = " ".join(_run_flags(run.config))
    offline = run.provider == "baseline"
    return f"hintbench run {flags} --out {shlex.quote(run.source.shown_path)}", offline
