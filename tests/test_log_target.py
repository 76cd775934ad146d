"""Where a log may be written: what --force may and may not replace (ca_biped.logs.targets)."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from ca_biped.logs.format import active_path_for
from ca_biped.logs.targets import check_log_target
from ca_biped.logs.writer import RolloutLogWriter
from ca_biped.sim.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim() -> Simulation:
    return Simulation()


@pytest.mark.parametrize("force", [False, True])
def test_a_named_pipe_is_never_replaced(tmp_path: Path, sim: Simulation, force: bool) -> None:
    target = tmp_path / "pipe.mcap"
    os.mkfifo(target)
    with pytest.raises(FileExistsError, match="is a named pipe, not a log file"):
        RolloutLogWriter(target, sim, overwrite=force)
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert not os.path.lexists(active_path_for(target))


@pytest.mark.skipif(os.geteuid() != 0, reason="mknod of a character device needs root")
def test_a_character_device_is_never_replaced(tmp_path: Path, sim: Simulation) -> None:
    target = tmp_path / "null.mcap"
    os.mknod(target, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # like /dev/null
    with pytest.raises(FileExistsError, match="is a character device"):
        RolloutLogWriter(target, sim, overwrite=True)
    assert stat.S_ISCHR(os.lstat(target).st_mode)


def test_a_directory_is_refused_before_any_work(tmp_path: Path, sim: Simulation) -> None:
    target = tmp_path / "logs"
    target.mkdir()
    with pytest.raises(FileExistsError, match="is a directory"):
        check_log_target(target, overwrite=True)
    with pytest.raises(FileExistsError, match="is a directory"):
        RolloutLogWriter(target, sim, overwrite=True)
    assert target.is_dir() and not os.path.lexists(active_path_for(target))


def test_the_rollout_command_refuses_a_directory_at_once(tmp_path: Path) -> None:
    target = tmp_path / "out"
    target.mkdir()
    run = subprocess.run(
        [sys.executable, "-m", "ca_biped.cli.main", "rollout", "--out", str(target), "--force"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert run.returncode != 0
    assert "is a directory" in run.stderr
    assert not os.path.lexists(active_path_for(target))


def test_a_running_rollouts_file_is_not_touched_even_with_force(
    tmp_path: Path, sim: Simulation
) -> None:
    target = tmp_path / "same.mcap"
    first = RolloutLogWriter(target, sim)
    try:
        with pytest.raises(FileExistsError, match=rf"being written by process {os.getpid()}"):
            RolloutLogWriter(target, Simulation(), overwrite=True)
        assert active_path_for(target).is_file()  # the first one's file is still there
    finally:
        first.abort()


def test_a_stale_partial_log_is_replaced_only_with_force(tmp_path: Path, sim: Simulation) -> None:
    target = tmp_path / "crashed.mcap"
    active_path_for(target).write_bytes(b"left by a killed rollout")
    with pytest.raises(FileExistsError, match="did not finish"):
        RolloutLogWriter(target, sim)
    writer = RolloutLogWriter(target, sim, overwrite=True)
    writer.abort()
    assert not os.path.lexists(active_path_for(target))
