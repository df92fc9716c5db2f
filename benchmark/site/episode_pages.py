"""The episode pages: one per episode, with its turns, maps and image hints.

They are most of a site build's work (about 70% on the shipped runs) and independent of each
other. With `jobs` > 1, `EpisodePages` has `jobs - 1` worker processes render them while this
process builds every other page, and then renders the rest itself alongside the workers.
The pages are the same bytes whichever process rendered them (tested): every input of a page
is in the run, its row and its problem, and each image is written once, by this process.

A worker that fails (killed, out of memory, an exception) loses nothing: its chunk is rendered
again here, where an exception then surfaces as it would without workers.
"""

from __future__ import annotations

import pickle
import queue
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from fractions import Fraction
from typing import Any

from markupsafe import Markup

from benchmark.problems.model import Problem
from benchmark.recording import pools  # a module reference: tests swap its process_pool
from benchmark.site import pages
from benchmark.site.contact import verdict_headline
from benchmark.site.episodes import episode_context
from benchmark.site.rendering import Renderer
from benchmark.site.runinfo import SiteRun
from benchmark.site.svg import base_defs

__all__ = ["EpisodePages", "Images", "PARALLEL_MIN_EPISODES", "episode_pages"]

Write = Callable[[str, bytes], None]
Chunk = tuple[int, list[int]]  # (run index, page-safe episode indices)

# Below this many pages, starting the workers (a fork server importing the site code, ~0.5 s)
# costs more than it saves.
PARALLEL_MIN_EPISODES = 200
CHUNK_PAGES = 40  # small chunks: whoever is free takes the next, so no process idles long
_MODULES = ("benchmark.site.episode_pages",)


class Images:
    """Image hints: copied from a recorded run, or re-rendered for a local run. `store` gets
    each image's file (path, bytes) once."""

    def __init__(self, store: Write):
        self.store = store
        self.done: set[str] = set()

    def src(self, run: SiteRun, problem: Problem | None, transcript: dict[str, Any],
            index: int, image: dict[str, Any]) -> str | None:
        """The site path of the image's PNG (written now if it is new), or None when it cannot
        be shown (no such recorded file, or a redraw that does not match its digest)."""
        digest = str(image.get("digest", ""))
        if len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
            return None
        if digest not in self.done:
            data = self._bytes(run, problem, transcript, index, digest)
            if data is None:
                return None
            self.store(f"images/{digest}.png", data)
            self.done.add(digest)
        return f"images/{digest}.png"

    @staticmethod
    def _bytes(run: SiteRun, problem: Problem | None, transcript: dict[str, Any], index: int,
               digest: str) -> bytes | None:
        recorded = run.image_file(digest)
        if recorded is not None:
            return recorded.read_bytes()
        if problem is None:
            return None
        # Deferred for start-up cost: Pillow, only for episodes whose prompts showed an image.
        from benchmark.hints.image import render_map

        turns = transcript.get("turns") or []
        previous = turns[index - 1].get("parsed") if index > 0 else None
        path = [(Fraction(str(x)), Fraction(str(y))) for x, y in previous] if previous else None
        image = render_map(problem, path)
        return image.png if image.digest == digest else None


def page_safe(run: SiteRun) -> list[dict[str, Any]]:
    """The run's episodes that get a page, in the run's order."""
    return [e for e in run.episodes if pages.is_page_safe(e)]


def episode_pages(render: Renderer, run: SiteRun, row: dict[str, Any],
                  problems: dict[str, Problem | None], defs: dict[str, Markup],
                  images: Images, indices: Sequence[int]) -> Iterator[tuple[str, str]]:
    """(path, text) of the episode pages `indices` (into `page_safe(run)`) that have a
    transcript. `row` is what the pages show of the run (`pages.episode_run`); `defs` holds
    each problem's map background (`svg.base_defs`), built once for every process."""
    safe = page_safe(run)
    for i in indices:
        e = safe[i]
        pid, trial = e["problem"], e["trial"]
        transcript = run.transcript(pid, trial)
        if transcript is None:
            continue
        problem = problems.get(pid)
        rel = pages.episode_href(run.id, pid, trial)

        def image_src(index: int, image: dict[str, Any], _t: dict[str, Any] = transcript,
                      _p: Problem | None = problem) -> str | None:
            src = images.src(run, _p, _t, index, image)
            return "../../../" + src if src else None  # from runs/<run>/<problem>/

        prev_e = safe[i - 1] if i > 0 else None
        next_e = safe[i + 1] if i + 1 < len(safe) else None
        context = episode_context(problem, transcript, image_src)
        yield rel, render(
            rel, "episode.html.j2", run=row, summary=e, problem=problem,
            defs=defs.get(pid) if problem else None,
            previous=_neighbour(run, prev_e), next=_neighbour(run, next_e),
            cassette=(f"{run.source.shown_path}/{pid}/trial-{trial}.json.gz"
                      if run.source.kind == "recorded" else None),
            transcript_path=(f"{run.source.shown_path}/episodes/{pid}/trial-{trial}.json"
                             if run.source.kind == "local" else None),
            error=transcript.get("error"),
            headline=verdict_headline(problem, e, transcript), **context)
        run.forget_transcript(pid, trial)


def _neighbour(run: SiteRun, e: dict[str, Any] | None) -> dict[str, Any] | None:
    if e is None:
        return None
    return {"href": pages.episode_href(run.id, e["problem"], e["trial"]),
            "problem": e["problem"], "trial": e["trial"], "outcome": e["outcome"]}


def chunks(runs: Sequence[SiteRun], size: int | None = None) -> list[Chunk]:
    """Every run's page-safe episodes, in order, cut into pieces of at most `size`
    (default `CHUNK_PAGES`)."""
    size = size or CHUNK_PAGES
    out: list[Chunk] = []
    for r, run in enumerate(runs):
        n = len(page_safe(run))
        out.extend((r, list(range(start, min(start + size, n)))) for start in range(0, n, size))
    return out


class EpisodePages:
    """Every episode page, written by `write`. With `jobs` > 1 (and enough pages), `jobs - 1`
    workers start rendering when the block is entered, while this process builds the other
    pages; `write` then renders what is left here alongside them, and writes it all. Every
    worker is gone when the block ends."""

    def __init__(self, runs: list[SiteRun], rows: list[dict[str, Any]],
                 problems: dict[str, Problem | None], jobs: int,
                 log: Callable[[str], None] = lambda _m: None):
        self.runs, self.rows, self.problems, self.log = runs, rows, problems, log
        # Every process draws with this process's backgrounds: each is built once a build.
        self.defs = {pid: base_defs(p) for pid, p in problems.items() if p is not None}
        self.by_workers = 0  # pages that workers rendered
        self.work = deque(chunks(runs))  # shared with the feeder: it takes from the front
        self.n_chunks = len(self.work)
        n_pages = sum(len(indices) for _r, indices in self.work)
        self._feeder = None
        if jobs > 1 and n_pages >= PARALLEL_MIN_EPISODES:
            # Pickled now, in this thread: a worker starting later must not see the runs while
            # this thread loads a transcript into one of them (a half-made cache entry).
            snapshot = pickle.dumps((runs, rows, problems, self.defs),
                                    protocol=pickle.HIGHEST_PROTOCOL)
            self._feeder = _Feeder(self.work, jobs - 1, (snapshot,))
        self.workers = jobs - 1 if self._feeder is not None else 0

    def __enter__(self) -> EpisodePages:
        if self._feeder is not None:
            self._feeder.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        if self._feeder is not None:
            self._feeder.stop()

    def write(self, render: Renderer, images: Images, write: Write) -> int:
        """Write every page (and each image once); returns the pages written."""
        left = self.n_chunks  # not yet written: each is rendered here or comes back once
        written = 0

        def here(chunk: Chunk) -> int:
            r, indices = chunk
            n = 0
            for rel, text in episode_pages(render, self.runs[r], self.rows[r], self.problems,
                                           self.defs, images, indices):
                write(rel, text.encode("utf-8"))
                n += 1
            return n

        feeder = self._feeder
        if feeder is None:
            return sum(here(chunk) for chunk in self.work)
        feeder_done = False
        while left:
            try:
                item = feeder.results.get_nowait()
            except queue.Empty:
                chunk = feeder.take()
                if chunk is not None:  # nothing has come back: render the next chunk here
                    written += here(chunk)
                    left -= 1
                    continue
                if feeder_done:
                    raise RuntimeError(f"site build: {left} chunk(s) of pages lost") from None
                item = feeder.results.get()  # every chunk is out: wait for the workers
            if item is None:  # the feeder is done; all it took was queued before this
                feeder_done = True
                continue
            chunk, future = item
            try:
                texts, found = future.result() if future is not None else (None, None)
            except Exception as exc:  # noqa: BLE001 - the chunk is rendered here instead
                texts = found = None
                self.log(f"a site worker failed ({type(exc).__name__}: {exc}); its pages are "
                         "rendered here")
            if texts is None or found is None:
                written += here(chunk)
            else:
                for rel, data in found:
                    digest = rel[len("images/"):-len(".png")]
                    if digest not in images.done:
                        images.done.add(digest)
                        write(rel, data)
                for rel, data in texts:
                    write(rel, data)
                written += len(texts)
                self.by_workers += len(texts)
            left -= 1
        return written


class _Feeder(threading.Thread):
    """Hands chunks to the worker pool, at most two per worker at a time, and puts each
    (chunk, its future) on `results`; a chunk it could not hand over comes back with None.
    Its pool is made here, off the build's thread: starting the fork server blocks."""

    def __init__(self, work: deque[Chunk], workers: int, setup_args: tuple[Any, ...]):
        super().__init__(name="hintbench-site-pages", daemon=True)
        self.work, self.workers, self.setup_args = work, workers, setup_args
        self.results: queue.Queue[tuple[Chunk, Future[Any] | None] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._stopping = threading.Event()

    def take(self) -> Chunk | None:
        """The next chunk nobody has taken, or None."""
        with self._lock:
            if not self.work or self._stopping.is_set():
                return None
            return self.work.popleft()

    def run(self) -> None:
        outstanding: dict[Future[Any], Chunk] = {}
        try:
            with pools.process_pool(self.workers, _MODULES, _init_worker, self.setup_args) as pool:
                while True:
                    while len(outstanding) < 2 * self.workers:
                        chunk = self.take()
                        if chunk is None:
                            break
                        try:
                            outstanding[pool.submit(_worker_chunk, *chunk)] = chunk
                        except BaseException:
                            self.results.put((chunk, None))
                            raise
                    if not outstanding or self._stopping.is_set():
                        break
                    done, _ = wait(outstanding, timeout=0.2, return_when=FIRST_COMPLETED)
                    for future in done:
                        self.results.put((outstanding.pop(future), future))
                if self._stopping.is_set():
                    raise _Stopped
        except BaseException:  # noqa: BLE001 - the build thread renders what is left
            pass
        finally:
            for future, chunk in outstanding.items():  # cancelled or unfinished: done here
                self.results.put((chunk, future if future.done() and not future.cancelled()
                                  else None))
            self.results.put(None)

    def stop(self) -> None:
        """Take no more chunks, drop the queued ones and wait until every worker is gone."""
        self._stopping.set()
        self.join()


class _Stopped(Exception):
    """The build stopped early (an error or an interrupt in its thread)."""


_state: dict[str, Any] = {}


def _init_worker(snapshot: bytes) -> None:
    runs, rows, problems, defs = pickle.loads(snapshot)  # noqa: S301 - made by this build
    _state.update(runs=runs, rows=rows, problems=problems, defs=defs, render=Renderer(),
                  sent=set())


def _worker_chunk(r: int, indices: list[int]
                  ) -> tuple[list[tuple[str, bytes]], list[tuple[str, bytes]]]:
    """In a worker: the chunk's pages, and the image files this worker has not sent before."""
    found: list[tuple[str, bytes]] = []
    images = Images(lambda rel, data: found.append((rel, data)))
    images.done = _state["sent"]
    texts = [(rel, text.encode("utf-8")) for rel, text in episode_pages(
        _state["render"], _state["runs"][r], _state["rows"][r], _state["problems"],
        _state["defs"], images, indices)]
    return texts, found
