"""The one parallel-execution helper: every study that runs many independent walks uses it.

Tasks run in worker processes of a :class:`concurrent.futures.ProcessPoolExecutor` (MuJoCo
releases no GIL worth having for one small model, so threads would not help). The start
method is the same everywhere:

* ``forkserver`` where the platform has it (Linux, macOS): a worker is forked from a clean
  server process that has imported no MuJoCo, BLAS or thread pool of the parent, so no
  thread is copied in an undefined state (the hazard of plain ``fork``), while workers
  start faster than under ``spawn`` because the server preloads this package;
* ``spawn`` elsewhere (Windows).

Everything sent to a worker must be picklable; each task is seeded from the job's seed and
its own index, never from shared state, so results do not depend on the number of workers
or the order in which tasks finish. The command-line option is ``--workers N`` everywhere.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from typing import Any, Final, TypeVar

from ca_biped.exceptions import ConfigError

__all__ = ["START_METHOD", "default_workers", "make_pool", "parallel_map", "validate_workers"]

_T = TypeVar("_T")
_R = TypeVar("_R")

#: The start method of every worker pool (see the module docstring).
START_METHOD: Final = (
    "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
)
# Modules the fork server imports once, so that each worker starts with them loaded.
_PRELOAD: Final = ["ca_biped.sim.simulation", "ca_biped.control.walking"]


def default_workers() -> int:
    """Cores this process may run on (at least 1): the default of ``--workers``."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def validate_workers(workers: object, name: str = "workers") -> int:
    """``workers`` as an int >= 1.

    Raises:
        ConfigError: Not an integer, or below 1 (the message names ``name``).
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(
            f"{name} = {workers!r} is out of range; valid: an integer >= 1 (this machine "
            f"has {default_workers()} usable cores)"
        )
    return workers


def make_pool(
    workers: int,
    initializer: Callable[..., None] | None = None,
    initargs: tuple[Any, ...] = (),
) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes with the package's one start method."""
    ctx = multiprocessing.get_context(START_METHOD)
    if START_METHOD == "forkserver":
        ctx.set_forkserver_preload(_PRELOAD)
    return ProcessPoolExecutor(
        max_workers=validate_workers(workers),
        mp_context=ctx,
        initializer=initializer,
        initargs=initargs,
    )


def parallel_map(
    func: Callable[[_T], _R],
    items: Sequence[_T],
    workers: int,
    *,
    progress: Callable[[int, int, _R], None] | None = None,
    executor: Executor | None = None,
) -> list[_R]:
    """``[func(item) for item in items]``, in order, over ``workers`` processes.

    With one worker (or one item) and no ``executor`` everything runs in this process, which
    keeps tracebacks simple and costs no start-up. ``func`` must be a module-level function.

    Args:
        func: The task.
        items: Its inputs.
        workers: Processes to use, >= 1.
        progress: Called as ``progress(done, total, result)`` as each task finishes (in
            completion order).
        executor: Run on this executor instead of a new local pool (it is not shut down).
    """
    workers = validate_workers(workers)
    total = len(items)
    out: list[_R | None] = [None] * total
    if executor is None and (workers <= 1 or total <= 1):
        for k, item in enumerate(items):
            result = func(item)
            out[k] = result
            if progress is not None:
                progress(k + 1, total, result)
        return out  # type: ignore[return-value]
    pool = executor if executor is not None else make_pool(min(workers, total))
    try:
        futures = {pool.submit(func, item): k for k, item in enumerate(items)}
        for done, future in enumerate(as_completed(futures), start=1):
            result = future.result()
            out[futures[future]] = result
            if progress is not None:
                progress(done, total, result)
    finally:
        if executor is None:
            pool.shutdown()
    return out  # type: ignore[return-value]
