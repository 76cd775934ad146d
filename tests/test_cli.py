"""Tests of the ``ca-biped`` command line (cli.main, cli.rollout) and scripts/rollout.py."""

from __future__ import annotations

import io
import os
import runpy
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from ca_biped.cli.main import SUBCOMMANDS, main
from ca_biped.cli.rollout import _ProgressBar, default_log_path
from ca_biped.logs.reader import load_log
from ca_biped.studies.parallel import default_workers

ROOT = Path(__file__).resolve().parents[1]


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ----------------------------------------------------------------------------- success


def test_rollout_writes_a_log_and_prints_a_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run.mcap"
    assert main(["rollout", "--duration", "1", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    (line,) = captured.out.strip().splitlines()
    assert line.startswith("completed: 0 strides")
    assert "did not fall" in line and "mean speed" in line and "cadence" in line
    assert str(out) in line and "kB" in line
    assert captured.err == ""  # stderr is not a terminal here: no progress bar
    log = load_log(out)
    assert log.result is not None and log.result["termination"] == "completed"
    assert log.run["log_interval_ticks"] == 3


def test_default_output_path_under_logs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    args = ["rollout", "--duration", "0.5", "--seed", "3", "--slope", "2.5", "--quiet"]
    assert main([*args, "--push-force", "40", "--push-time", "0.2"]) == 0
    expected = Path("logs") / "rollout_seed3_2.5deg_Free_0.5s_push40N-at0.2s.mcap"
    assert (tmp_path / expected).is_file()
    assert capsys.readouterr().out == ""  # --quiet
    assert default_log_path(0, -5.0, "Slow", 20.0) == Path("logs/rollout_seed0_-5deg_Slow_20s.mcap")


def test_existing_log_needs_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.mcap"
    out.write_bytes(b"keep me")
    assert main(["rollout", "--duration", "0.2", "--out", str(out), "--quiet"]) == 2
    line = _error_line(capsys)
    assert line.startswith("ca-biped rollout: error:") and "--force" in line
    assert out.read_bytes() == b"keep me"
    assert main(["rollout", "--duration", "0.2", "--out", str(out), "--quiet", "--force"]) == 0
    assert load_log(out).result is not None


def test_no_log_and_full_rate(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["rollout", "--duration", "0.2", "--no-log"]) == 0
    assert "no log" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []
    out = tmp_path / "full.mcap"
    assert main(["rollout", "--duration", "0.2", "--full-rate", "--out", str(out)]) == 0
    log = load_log(out)
    assert log.run["log_interval_ticks"] == 1
    assert log.n_samples == 50  # every control tick of 0.2 s at 250 Hz


def test_fallen_rollout_exits_zero(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fall.mcap"
    args = ["rollout", "--duration", "3", "--push-force", "2000", "--push-time", "0.1"]
    assert main([*args, "--out", str(out)]) == 0
    line = capsys.readouterr().out
    assert line.startswith("fell:") and "fell (" in line
    assert load_log(out).result["fell"] is True  # type: ignore[index]


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--duration", "-1"], "duration_s"),
        (["--duration", "0"], "duration_s"),
        (["--duration", "nan"], "duration_s = nan is not finite"),
        (["--duration", "1e12"], "valid: > 0 up to 86400 s"),
        (["--slope", "nan"], "slope_deg"),
        (["--slope", "90"], "slope_deg"),
        (["--seed", "-4"], "seed"),
        (["--push-force", "100"], "--push-time"),
        (["--push-time", "1"], "--push-force"),
        (["--push-force", "100", "--push-time", "1", "--push-duration", "0"], "duration"),
        (["--push-force", "1e9", "--push-time", "1"], "force"),
        (["--log-rate", "1000"], "control rate"),
        (["--log-rate", "-5"], "log_rate_hz"),
        (["--no-log", "--out", "x.mcap"], "exclude"),
        (["--config", "/nonexistent/ctrl.json"], "not found"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    args: list[str],
    expected: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["rollout", "--duration", "0.1", *args]) == 2
    line = _error_line(capsys)
    assert line.startswith("ca-biped rollout: error:")
    assert expected in line
    assert not (tmp_path / "logs").exists() or not any((tmp_path / "logs").iterdir())


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rollout", "--speed-class", "Sprint"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main(["rollout", "--duration", "abc"]) == 2
    assert main(["rollout", "--log-rate", "50", "--full-rate"]) == 2
    assert main([]) == 2
    assert main(["fly"]) == 2
    capsys.readouterr()
    assert main(["--help"]) == 0
    assert "rollout" in capsys.readouterr().out
    assert main(["--version"]) == 0


def test_unwritable_output_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert main(["rollout", "--duration", "0.2", "--out", str(blocker / "x.mcap")]) == 2
    assert "error" in _error_line(capsys)
    assert main(["rollout", "--duration", "0.2", "--out", str(tmp_path / "no" / "x.mcap")]) == 2
    assert "does not exist" in _error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only directories")
def test_read_only_output_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["rollout", "--duration", "0.2", "--out", str(locked / "x.mcap")]) == 2
        assert "Permission denied" in _error_line(capsys)
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


# ----------------------------------------------------------------------------- signals


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_the_rollout_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    """Failed before the exit status was 128 + signal: an interrupted rollout exited 0."""
    out = tmp_path / "sig.mcap"
    active = tmp_path / "sig.mcap.active"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ca_biped.cli.main",
            "rollout",
            "--duration",
            "60",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        # Wait until the log is being written and has grown well past its start (header,
        # schemas, metadata and attachments are about 20 kB; a chunk of 1 s is ~40 kB).
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            if active.exists() and active.stat().st_size > 100_000:
                break
            time.sleep(0.005)
        assert proc.poll() is None, "the rollout ended before it could be interrupted"
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    # 128 + the signal number, so a script can tell an interrupted run from a completed one.
    assert proc.returncode == 128 + int(sig), stderr
    assert "Traceback" not in stderr
    assert stdout.startswith("interrupted:")
    assert out.is_file() and not active.exists()
    log = load_log(out)  # a finished file: no salvage warning
    assert log.finished
    assert log.result is not None and log.result["termination"] == "interrupted"
    assert 0 < log.result["duration_s"] < 60
    assert log.n_samples > 0


# ----------------------------------------------------------------------------- pieces


def test_progress_bar_draws_on_percent_changes() -> None:
    stream = io.StringIO()
    bar = _ProgressBar(stream, width=10)
    bar(0.0, 2.0)
    bar(0.001, 2.0)  # same percentage: no redraw
    bar(1.0, 2.0)
    bar(2.0, 2.0)
    bar.close()
    text = stream.getvalue()
    assert text.count("\r") == 3
    assert "[#####.....]  50%" in text and "[##########] 100%" in text
    assert text.endswith("\n")


def test_subcommand_table() -> None:
    names = [c.name for c in SUBCOMMANDS]
    assert names == [
        "rollout",
        "plot",
        "report",
        "classify",
        "dataset",
        "stability",
        "tune",
        "bench",
    ]
    assert all(callable(c.add_arguments) and callable(c.run) for c in SUBCOMMANDS)


def test_help_states_the_log_rate_used_and_the_shared_options(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["rollout", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the help lines
    assert "83.3 Hz" in text
    for option in ("--out", "--seed", "--force"):
        assert option in text
    assert main(["bench", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--workers N" in text and "--quick" in text and "--json" in text
    assert f"(default: the {default_workers()} usable cores)" in text


def test_scripts_rollout_wraps_the_cli(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", ["rollout.py", "--duration", "0.2", "--no-log"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # runpy: module already imported
        with pytest.raises(SystemExit) as exc:
            runpy.run_path(str(ROOT / "scripts" / "rollout.py"), run_name="__main__")
    assert exc.value.code == 0
    assert capsys.readouterr().out.startswith("completed:")
