"""Progress lines of the studies' sweeps: one line per finished item."""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

__all__ = ["Progress", "progress_lines"]

_R = TypeVar("_R")

Progress = Callable[[str], None]
"""Receives one line per finished sweep item (e.g. to print on stderr)."""


def progress_lines(
    progress: Progress | None, describe: Callable[[_R], str]
) -> Callable[[int, int, _R], None] | None:
    """The ``progress`` hook of :func:`~ca_biped.studies.parallel.parallel_map` that sends
    ``"done/total <describe(result)>"`` to ``progress`` (None when ``progress`` is None)."""
    if progress is None:
        return None
    sink = progress

    def hook(done: int, total: int, result: _R) -> None:
        sink(f"{done}/{total} {describe(result)}")

    return hook
