"""Bad options are refused before any work, naming the option, its unit and valid range.

Each case failed before the checks were added: the command ran (part of) its work first, or
accepted the value, or failed with a message that named no option.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ca_biped.cli.main import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["tune", "--out", "/nonexistent/t.json"], "the folder /nonexistent does not exist"),
        (["tune", "--population", "-1"], "argument --population: -1 is out of range"),
        (["tune", "--generations", "-1"], "argument --generations: -1 is out of range"),
        (["tune", "--duration", "nan"], "argument --duration: nan is out of range"),
        (["stability", "--slopes", "nan"], "argument --slopes: nan is out of range"),
        (["stability", "--slopes", "90"], "valid: -20 to 20 deg"),
        (["stability", "--max-force", "-5"], "valid: greater than 0 to 5000 N"),
        (["stability", "--push-duration", "0"], "valid: greater than 0 to 10 s"),
        (["stability", "--strides", "100000"], "argument --strides: 100000 is out of range"),
        (["stability", "--settle-strides", "0"], "valid: 1 to 1000 strides"),
        (["stability", "--max-iter", "1e9"], "'1e9' is not an integer number of iterations"),
        (["stability", "--push-iterations", "1000"], "valid: 0 to 30 steps"),
        (["stability", "--recovery-strides", "0"], "argument --recovery-strides: 0 is out of"),
        (["stability", "--tol", "5"], "valid: greater than 0 to 1 [m, rad, m/s, rad/s]"),
        (["stability", "--eps", "1e-4", "1"], "--eps: 1.0 is out of range; valid: greater than 0"),
        (["stability", "--sweep-eps", "inf"], "--sweep-eps: inf is out of range"),
        (["rollout", "--duration", "nan"], "duration_s = nan is not finite"),
        (["rollout", "--duration", "1e12"], "valid: > 0 up to 86400 s"),
        (
            ["rollout", "--duration", "5", "--push-force", "50", "--push-time", "30"],
            "the push starts at 30 s, when the 5 s rollout is over",
        ),
        (
            ["rollout", "--push-force", "50", "--push-time", "1", "--push-duration", "-1"],
            "valid: greater than 0 up to 10.0 s",
        ),
    ],
)
def test_a_bad_option_is_named_before_any_work(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = "/nonexistent/t.json" if "/nonexistent/t.json" in argv else str(tmp_path / "out")
    if argv[0] == "rollout":
        out += ".mcap"
    full = argv if "--out" in argv else [argv[0], "--out", out, *argv[1:]]
    assert main(full) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not list(tmp_path.iterdir()), "nothing may be written"


def test_a_binary_config_file_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "config.json"
    config.write_bytes(bytes(range(128, 256)))
    assert main(["rollout", "--config", str(config), "--out", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert f"controller config {config} is not a UTF-8 text (JSON) file" in err
