"""Tests of the figures of a log (ca_biped.figures.plots and the figure modules it draws
with) and of the plot/report commands (ca_biped.cli.plot, ca_biped.cli.report)."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import itertools
import json
import warnings
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from scipy import stats

from ca_biped.analysis.error_analysis import analyse_errors, write_error_tables
from ca_biped.analysis.gait_cycles import SKIP_STRIDES
from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.cli.main import main
from ca_biped.control.reference import JOINTS, load_normative
from ca_biped.figures.ca_timeline import plot_ca_timeline
from ca_biped.figures.plots import FIGURE_NAMES, plot_log
from ca_biped.figures.stick_diagram import plot_stick_diagram
from ca_biped.figures.style import save_figure
from ca_biped.logs.reader import RolloutLog, load_log
from ca_biped.run.rollout import RolloutOptions, run_rollout
from ca_biped.sim.simulation import Push

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
DPI = 150  # the lowest the module accepts: fast, still a real figure


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One walking log (8 s), a too-short one (1 s), a fallen one and a non-MCAP file."""
    root = tmp_path_factory.mktemp("plot_logs")
    out = {
        "walk": root / "walk.mcap",
        "short": root / "short.mcap",
        "fall": root / "fall.mcap",
        "bad": root / "not_a_log.mcap",
    }
    run_rollout(RolloutOptions(duration_s=8.0, log_path=out["walk"]))
    run_rollout(RolloutOptions(duration_s=1.0, log_path=out["short"]))
    fell = run_rollout(
        RolloutOptions(duration_s=4.0, push=Push(3000.0, 1.0, 0.3), log_path=out["fall"])
    )
    assert fell.fell, "the huge push must topple the walker"
    out["bad"].write_text("this is not an MCAP file\n", encoding="utf-8")
    return out


@pytest.fixture(scope="module")
def walk(logs: dict[str, Path]) -> RolloutLog:
    return load_log(logs["walk"])


@pytest.fixture(scope="module")
def walk_plot(
    logs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[int, Path, str, str]:
    """``ca-biped plot`` on the walking log, run once: (status, out dir, stdout, stderr)."""
    out = tmp_path_factory.mktemp("walk_plot")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        status = main(
            ["plot", str(logs["walk"]), "--out", str(out), "--format", "png", "svg", "--dpi", "150"]
        )
    return status, out, stdout.getvalue(), stderr.getvalue()


def _check_png(path: Path, min_kb: float = 20.0) -> np.ndarray:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert len(data) > min_kb * 1000, f"{path} is only {len(data)} bytes"
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 400 and image.shape[1] > 400
    # A real figure: many distinct colours, not one flat fill.
    assert float(image[..., :3].std()) > 0.05
    rgb = np.round(image[..., :3] * 255).astype(np.int64)
    assert np.unique(rgb[..., 0] * 65536 + rgb[..., 1] * 256 + rgb[..., 2]).size > 50
    return image


# ----------------------------------------------------------------------------- figures


@pytest.mark.parametrize("name", FIGURE_NAMES)
def test_each_figure_is_a_valid_image(name: str, walk_plot: tuple[int, Path, str, str]) -> None:
    status, out, _, stderr = walk_plot
    assert status == 0, stderr
    _check_png(out / f"{name}.png")
    svg = (out / f"{name}.svg").read_text(encoding="utf-8")
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg


def test_plot_command_writes_every_figure_and_prints_the_table(
    walk_plot: tuple[int, Path, str, str],
) -> None:
    status, out, stdout, stderr = walk_plot
    assert status == 0
    assert stderr == ""  # nothing skipped on a good walk
    for name in FIGURE_NAMES:
        assert f"{name}: " in stdout
    for joint in JOINTS:
        assert any(line.startswith(joint) for line in stdout.splitlines())
    assert (out / "error_analysis.csv").is_file() and (out / "error_analysis.json").is_file()
    n = len(FIGURE_NAMES)
    assert f"{n} of {n} figures drawn" in stdout


def test_pdf_output_and_bad_format(walk: RolloutLog, tmp_path: Path) -> None:
    fig = plot_ca_timeline(walk)
    pdf = save_figure(fig, tmp_path / "timeline.pdf")
    assert pdf.read_bytes()[:5] == b"%PDF-"
    with pytest.raises(ValueError, match="valid: png, svg, pdf"):
        save_figure(fig, tmp_path / "timeline.gif")
    with pytest.raises(ValueError, match="dpi"):
        save_figure(fig, tmp_path / "timeline.png", dpi=72)


def test_ca_timeline_highlights_mismatches(walk: RolloutLog, tmp_path: Path) -> None:
    tr = walk.transitions.copy()
    assert not tr["mismatch"].any()
    pick = [len(tr) // 2]
    tr["mismatch"][pick] = True
    tr["predicted_code"][pick] = (tr["to_code"][pick] + 3) % 16
    t_bad = float(tr["time_s"][pick[0]])
    bad = dataclasses.replace(walk, transitions=tr)
    fig = plot_ca_timeline(bad, span_s=3.0)
    start, end = fig.axes[0].get_xlim()
    # The default window moves to the trouble: it opens 1 s before the first mismatch.
    assert start == pytest.approx(max(0.0, t_bad - 1.0)) and end == pytest.approx(start + 3.0)
    assert "1 shown, 1 in the log" in fig.texts[0].get_text()
    # Red marks exist only in the mismatching leg's panel.
    leg = 0 if tr["leg"][pick[0]] == "left" else 1
    red = [ln for ln in fig.axes[leg].lines if ln.get_color() == "#d62728"]
    assert red and not [ln for ln in fig.axes[1 - leg].lines if ln.get_color() == "#d62728"]


def test_stick_diagram_rejects_bad_arguments(walk: RolloutLog) -> None:
    with pytest.raises(ValueError, match="n_strides"):
        plot_stick_diagram(walk, n_strides=0)
    with pytest.raises(ValueError, match="frames_per_stride"):
        plot_stick_diagram(walk, frames_per_stride=2)


# ----------------------------------------------------------------------------- numbers


def test_error_analysis_matches_an_independent_computation(
    walk: RolloutLog, tmp_path: Path
) -> None:
    """Resample, pool and compare by hand; only the contact events come from gait_events."""
    t = walk.time_s
    pct = np.arange(0.0, 100.0 + 1e-9, 2.0)
    cycles = []
    for leg in (0, 1):
        hs = detect_gait_events(t, walk.foot_normal_force[:, leg]).heel_strikes_s[SKIP_STRIDES:]
        assert len(hs) >= 3
        for a, b in itertools.pairwise(hs):
            grid = a + (b - a) * pct / 100.0
            cycles.append(
                [np.interp(grid, t, walk.joint_positions[:, 3 * leg + j]) for j in range(3)]
            )
    mean = np.mean(np.array(cycles), axis=0)
    ref = load_normative(walk.run["speed_class"])
    analysis = analyse_errors(walk)
    assert analysis.n_cycles == len(cycles)
    csv_path, json_path = write_error_tables(analysis, tmp_path)
    rows = {r["joint"]: r for r in csv.DictReader(csv_path.open(encoding="utf-8"))}
    payload = json.loads(json_path.read_text(encoding="utf-8"))
    for j, joint in enumerate(JOINTS):
        sim = np.degrees(mean[j])
        hum = np.degrees(ref.mean_rad[joint])
        expected = {
            "rmse_deg": float(np.sqrt(np.mean((sim - hum) ** 2))),
            "mae_deg": float(np.mean(np.abs(sim - hum))),
            "pearson_r": float(np.corrcoef(sim, hum)[0, 1]),
            "spearman_rho": float(stats.spearmanr(sim, hum).statistic),
        }
        got = analysis.joints[joint]
        for key, value in expected.items():
            assert getattr(got, key) == pytest.approx(value, abs=1e-9), (joint, key)
            assert float(rows[joint][key]) == pytest.approx(value, abs=1e-9)
            assert payload["joints"][joint][key] == pytest.approx(value, abs=1e-9)
    # The walk is a gait, not noise: hip and knee follow the human shape.
    assert analysis.joints["hip"].pearson_r > 0.8 and analysis.joints["knee"].pearson_r > 0.8


# ----------------------------------------------------------------------------- bad input


def _stderr_lines(capsys: pytest.CaptureFixture[str]) -> tuple[str, list[str]]:
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.out, captured.err.strip().splitlines()


def test_too_short_log_draws_what_it_can(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(["plot", str(logs["short"]), "--out", str(tmp_path), "--dpi", str(DPI)])
    out, err = _stderr_lines(capsys)
    assert status == 0
    for name in ("stick_diagram", "ca_timeline"):
        _check_png(tmp_path / f"{name}.png")
    for name in ("human_comparison", "error_analysis"):
        assert not (tmp_path / f"{name}.png").exists()
        (line,) = [ln for ln in err if f"{name} skipped" in ln]
        assert "too few complete strides" in line
    assert not (tmp_path / "error_analysis.csv").exists()
    assert "figures drawn" in out


def test_fallen_log_draws_what_it_can(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    result = plot_log(logs["fall"], tmp_path, dpi=DPI)
    assert result.log.termination == "fell"
    assert {"stick_diagram", "ca_timeline"} <= set(result.figures)
    assert "human_comparison" in result.skipped and "'fell'" in result.skipped["human_comparison"]
    assert set(result.figures) | set(result.skipped) == set(FIGURE_NAMES)
    _check_png(tmp_path / "stick_diagram.png")


def test_unreadable_file_fails_with_one_line(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    status = main(["plot", str(logs["bad"]), "--out", str(tmp_path)])
    _, err = _stderr_lines(capsys)
    assert status == 2
    assert len(err) == 1 and "not an MCAP file" in err[0] and str(logs["bad"]) in err[0]
    status = main(["plot", str(tmp_path / "missing.mcap"), "--out", str(tmp_path)])
    _, err = _stderr_lines(capsys)
    assert status == 2 and len(err) == 1 and "no such file" in err[0]


def test_log_without_data_fails_with_one_line(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # The first few kB of a log, as left by a crash: the run metadata, but no messages.
    cut = tmp_path / "crashed.mcap.active"
    cut.write_bytes(logs["walk"].read_bytes()[:4000])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load_log(cut).n_samples == 0
    status = main(["plot", str(cut), "--out", str(tmp_path / "figs")])
    _, err = _stderr_lines(capsys)
    assert status == 2
    assert len(err) == 1 and "no figure could be drawn" in err[0] and "0 state samples" in err[0]
    assert not list((tmp_path / "figs").glob("*.png"))


# ----------------------------------------------------------------------------- report


def test_report_command_writes_markdown_and_html(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    argv = ["report", str(logs["walk"]), str(logs["short"]), "--out", str(out)]
    status = main([*argv, "--dpi", str(DPI), "--title", "Test | report"])
    stdout, err = _stderr_lines(capsys)
    assert status == 0, err
    assert "report.md" in stdout
    md = (out / "report.md").read_text(encoding="utf-8")
    page = (out / "report.html").read_text(encoding="utf-8")
    assert md.startswith("# Test | report")
    # Every figure of the walk is shown, and every linked file exists.
    for name in FIGURE_NAMES:
        assert f"(walk/{name}.png)" in md
        assert f'src="walk/{name}.png"' in page
    for link in (s.split(")")[0] for s in md.split("](")[1:]):
        assert (out / link).is_file(), link
    # Run metadata, the error table and the short log's skipped figures with the reason.
    assert "| termination | completed |" in md and "| speed class | Free |" in md
    analysis = analyse_errors(load_log(logs["walk"]))
    hip = analysis.joints["hip"]
    assert f"| hip | {hip.rmse_deg:.2f} | {hip.mae_deg:.2f} | {hip.pearson_r:.3f} |" in md
    assert "- human_comparison: too few complete strides" in md
    assert "<table>" in page and "too few complete strides" in page
    assert any("short.mcap: human_comparison skipped" in line for line in err)


def test_report_with_an_unreadable_log_still_reports_the_others(
    logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    status = main(
        ["report", str(logs["fall"]), str(logs["bad"]), "--out", str(out), "--dpi", str(DPI)]
    )
    _, err = _stderr_lines(capsys)
    assert status == 2
    assert err[-1].startswith("ca-biped report: error: no figure from 1 log(s)")
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "fall/stick_diagram.png" in md
    assert "The file could not be read" in md and "not an MCAP file" in md
