"""A worker pool that fails on purpose, for the tests of work shared with worker processes."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from concurrent.futures.process import BrokenProcessPool
from typing import Any


class FlakyPool:
    """Runs each submitted call here. Every odd submit's future fails with RuntimeError("a
    worker's chunk failed"), and submit number `broken_at` raises BrokenProcessPool("the pool
    broke"), as a pool whose worker was killed does."""

    def __init__(self, broken_at: int) -> None:
        self.broken_at = broken_at
        self.n = 0

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        self.n += 1
        if self.n == self.broken_at:
            raise BrokenProcessPool("the pool broke")
        future: Future = Future()
        if self.n % 2:
            future.set_exception(RuntimeError("a worker's chunk failed"))
        else:
            future.set_result(fn(*args))
        return future


def flaky_pool(broken_at: int) -> Callable[..., Any]:
    """A stand-in for `recording.process_pool` / `forking_pool` that yields a FlakyPool, this
    process playing the worker (its state set up once)."""

    @contextlib.contextmanager
    def make(jobs: int, modules: tuple[str, ...], setup: Callable[..., None] | None = None,
             setup_args: tuple[Any, ...] = ()) -> Iterator[FlakyPool]:
        if setup is not None:
            setup(*setup_args)
        yield FlakyPool(broken_at)

    return make
