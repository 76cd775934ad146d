"""Where a log may be written: the checks every log target passes before any work.

A rollout writes ``NAME.mcap.active`` and renames it to ``NAME.mcap`` when it finishes
(:mod:`ca_biped.logs.writer`). These checks keep that from ever damaging anything: what is
not a regular file is never replaced, with or without ``--force``, and a ``.active`` file
that a running rollout holds locked (POSIX ``flock``) is never touched. Imports no MuJoCo,
so a command can check its output before it loads the simulator.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path
from typing import Any

from ca_biped.logs.format import active_path_for

__all__ = [
    "check_log_target",
    "is_locked",
    "is_regular",
    "kind_of",
    "lexists",
    "lock_exclusive",
    "lock_holder",
]


def lexists(path: Path) -> bool:
    """Whether anything (a file, a folder, a device, a dangling link) has this name."""
    return os.path.lexists(path)


def kind_of(path: Path) -> str:
    """What a path names, in words ("a directory", "a symbolic link", ...)."""
    mode = os.lstat(path).st_mode
    for test, word in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISLNK, "a symbolic link"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a named pipe"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return word
    return "not a regular file"


def is_regular(path: Path) -> bool:
    return stat.S_ISREG(os.lstat(path).st_mode)


def lock_exclusive(file: Any) -> None:
    """Hold an exclusive advisory lock on an open file (POSIX ``flock``; a no-op elsewhere).

    Raises:
        BlockingIOError: Another open file holds the lock.
    """
    if sys.platform == "win32":  # pragma: no cover - no flock on Windows
        return
    import fcntl

    fcntl.flock(file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)


def lock_holder(path: Path) -> str:
    """Which process holds the lock on ``path``: "process 1234" from Linux's /proc/locks, or
    "another process" where that cannot be read."""
    try:
        inode = os.stat(path).st_ino
        with open("/proc/locks", encoding="ascii") as locks:
            for line in locks:
                fields = line.split()
                # "1: FLOCK  ADVISORY  WRITE 4242 fd:01:1234 0 EOF"
                if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5].endswith(f":{inode}"):
                    return f"process {fields[4]}"
    except OSError:
        pass
    return "another process"


def is_locked(path: Path) -> bool:
    """Whether a rollout is writing ``path`` now (it holds the file's lock)."""
    if sys.platform == "win32":  # pragma: no cover
        return False
    try:
        with open(path, "rb") as file:
            lock_exclusive(file)
    except BlockingIOError:
        return True
    except OSError:
        return False
    return False


def check_log_target(path: Path, *, overwrite: bool) -> None:
    """Refuse a log location before any work: check what ``path`` and its ``.active`` name.

    * An existing ``path`` that is not a regular file (a directory, a device, a pipe, a
      link) is never replaced, with or without ``overwrite``.
    * An existing regular ``path`` is replaced only with ``overwrite``.
    * A ``.active`` file that a running rollout holds locked is never touched; a stale one
      (a crashed rollout's) is replaced only with ``overwrite``.

    Raises:
        FileExistsError: The location is taken; the message says by what and what to do.
    """
    active = active_path_for(path)
    for name in (path, active):
        if lexists(name) and not is_regular(name):
            raise FileExistsError(
                f"{name} exists and is {kind_of(name)}, not a log file; it is never replaced "
                "(with or without --force): give the name of a new or existing .mcap file"
            )
    if lexists(active) and is_locked(active):
        raise FileExistsError(
            f"{active} is being written by {lock_holder(active)} (a running rollout); wait "
            "for it to finish or choose another name (--force does not override a running "
            "rollout)"
        )
    if lexists(path) and not overwrite:
        raise FileExistsError(f"log {path} already exists (overwrite it with --force)")
    if lexists(active) and not overwrite:
        raise FileExistsError(
            f"partial log {active} exists, left by a rollout that did not finish; read it with "
            "the log reader (it salvages complete chunks), remove it, or overwrite with --force"
        )
