"""Tests of the vertical ground-reaction figure (ca_biped.figures.ground_reaction): the
peak/trough rule on synthetic curves, the stance curves of a real walk, and the figure as
:func:`ca_biped.figures.plots.plot_log` draws or skips it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

from ca_biped import constants as C
from ca_biped.analysis.gait_cycles import SKIP_STRIDES
from ca_biped.analysis.gait_events import detect_gait_events, stride_table
from ca_biped.exceptions import ModelError, NotEnoughDataError
from ca_biped.figures.ground_reaction import (
    MIN_STANCES,
    STANCE_PCT,
    StancePeaks,
    log_body_weight_n,
    log_stance_forces,
    normalise_stances,
    plot_ground_reaction,
    stance_force_peak_indices,
    stance_force_peaks,
)
from ca_biped.figures.plots import FIGURE_NAMES, plot_log
from ca_biped.logs.reader import RolloutLog, load_log
from ca_biped.run.rollout import RolloutOptions, run_rollout

DPI = 150  # the lowest the figures accept: fast, still a real figure


# ----------------------------------------------------------------------------- peaks
# Pure functions on synthetic curves: marked unit here (the module's fixtures walk).


@pytest.mark.unit
def test_a_known_double_hump_gives_its_exact_peaks_and_trough() -> None:
    # Piecewise linear with knots on the 1 % grid: the extremes are exactly the knots. The
    # ends are 0, lower than the trough, so the trough must be sought between the peaks.
    curve = np.interp(STANCE_PCT, [0, 25, 50, 75, 100], [0.0, 1.2, 0.7, 1.1, 0.0])
    assert stance_force_peaks(curve) == StancePeaks(1.2, 0.7, 1.1)
    assert stance_force_peak_indices(curve) == (25, 50, 75)


@pytest.mark.unit
def test_the_trough_is_the_minimum_between_the_peaks_not_at_mid_stance() -> None:
    curve = np.interp(STANCE_PCT, [0, 10, 40, 60, 90, 100], [0.0, 1.0, 0.55, 0.8, 1.25, 0.1])
    assert stance_force_peaks(curve.tolist()) == StancePeaks(1.0, 0.55, 1.25)
    assert stance_force_peak_indices(curve) == (10, 40, 90)


@pytest.mark.unit
def test_a_flat_curve_gives_three_equal_values() -> None:
    curve = np.full(STANCE_PCT.size, 0.8)
    assert stance_force_peaks(curve) == StancePeaks(0.8, 0.8, 0.8)
    # Ties go to the earliest sample of each half.
    assert stance_force_peak_indices(curve) == (0, 0, 50)


@pytest.mark.unit
def test_single_humps_give_a_trough_equal_to_the_lower_peak() -> None:
    centred = np.interp(STANCE_PCT, [0, 50, 100], [0.0, 1.5, 0.0])
    # On an odd grid the mid sample (50 %) is in both halves: one hump, three equal values.
    assert stance_force_peaks(centred) == StancePeaks(1.5, 1.5, 1.5)
    early = np.interp(STANCE_PCT, [0, 30, 100], [0.0, 1.4, 0.0])
    p = stance_force_peaks(early)
    assert p.peak1 == 1.4 and p.trough == p.peak2 == pytest.approx(1.0)  # 1.4 * 50 / 70


@pytest.mark.unit
def test_short_and_even_length_curves() -> None:
    assert stance_force_peak_indices([1.0, 0.0, 2.0]) == (0, 1, 2)  # middle in both halves
    assert stance_force_peaks([0.0, 2.0, 1.0, 3.0]) == StancePeaks(2.0, 1.0, 3.0)
    assert stance_force_peak_indices([0.0, 2.0, 1.0, 3.0]) == (1, 2, 3)


@pytest.mark.unit
@pytest.mark.parametrize(
    ("curve", "match"),
    [
        ([1.0, 2.0], "at least 3 samples"),
        ([], "at least 3 samples"),
        (np.ones((3, 3)), "1-D"),
        ([0.0, np.nan, 1.0, 0.5], r"curve\[1\] = nan"),
        ([0.0, 1.0, np.inf], "finite"),
    ],
)
def test_bad_curves_raise_naming_the_problem(curve: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        stance_force_peaks(curve)  # type: ignore[arg-type]


@pytest.mark.unit
def test_normalise_stances_resamples_each_stance_onto_the_grid() -> None:
    t = np.linspace(0.0, 4.0, 401)
    out = normalise_stances(t, 3.0 * t, [0.5, 2.0], [1.0, 3.0])
    assert out.shape == (2, STANCE_PCT.size)
    np.testing.assert_allclose(out[0], 3.0 * (0.5 + 0.5 * STANCE_PCT / 100), atol=1e-12)
    np.testing.assert_allclose(out[1], 3.0 * (2.0 + 1.0 * STANCE_PCT / 100), atol=1e-12)
    with pytest.raises(ValueError, match="one length"):
        normalise_stances(t, t, [0.5, 2.0], [1.0])
    with pytest.raises(ValueError, match="stance 1: toe-off"):
        normalise_stances(t, t, [0.5, 2.0], [1.0, 2.0])


# ----------------------------------------------------------------------------- real logs


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A walk long enough for the figure (8 s) and one too short for it (1 s)."""
    root = tmp_path_factory.mktemp("grf_logs")
    out = {"walk": root / "walk.mcap", "short": root / "short.mcap"}
    run_rollout(RolloutOptions(duration_s=8.0, log_path=out["walk"]))
    run_rollout(RolloutOptions(duration_s=1.0, log_path=out["short"]))
    return out


@pytest.fixture(scope="module")
def walk(logs: dict[str, Path]) -> RolloutLog:
    return load_log(logs["walk"])


def test_body_weight_is_the_attached_models_mass_times_gravity(walk: RolloutLog) -> None:
    # models/biped.xml is the 70 kg adult of Winter's tables, under 9.81 m/s^2.
    assert log_body_weight_n(walk) == pytest.approx(C.BODY_MASS_KG * C.GRAVITY_MPS2, rel=1e-9)
    with pytest.raises(ModelError, match=r"no model attachment 'biped\.xml'"):
        log_body_weight_n(dataclasses.replace(walk, attachments=("controller_config.json",)))


def test_stance_curves_are_the_converged_stances_in_body_weights(walk: RolloutLog) -> None:
    forces = log_stance_forces(walk)
    bw = forces.body_weight_n
    t = walk.time_s
    stride_s = []
    for foot in (0, 1):
        force = walk.foot_normal_force[:, foot]
        table = stride_table(detect_gait_events(t, force))
        hs, to = table.start_s[SKIP_STRIDES:], table.toe_off_s[SKIP_STRIDES:]
        curves = forces.curves_bw[foot]
        assert curves.shape == (len(hs), STANCE_PCT.size) and len(hs) >= MIN_STANCES
        np.testing.assert_allclose(forces.stance_s[foot], to - hs)
        # One stance by hand, from the log's own samples.
        k = len(hs) // 2
        by_hand = np.interp(hs[k] + (to[k] - hs[k]) * STANCE_PCT / 100, t, force) / bw
        np.testing.assert_allclose(curves[k], by_hand, rtol=1e-12)
        # Heel strike and toe-off are dated at the contact threshold's crossing, so every
        # stance starts and ends at the threshold.
        np.testing.assert_allclose(curves[:, [0, -1]] * bw, C.CONTACT_THRESHOLD_N, rtol=1e-6)
        stride_s.append(float(np.mean(table.duration_s[SKIP_STRIDES:])))
    # On level ground the vertical momentum returns each stride, so the two feet's impulse
    # per stride is one body weight times the stride time.
    impulse_bw_s = sum(
        float(np.mean(np.trapezoid(forces.curves_bw[f], STANCE_PCT / 100) * forces.stance_s[f]))
        for f in (0, 1)
    )
    assert impulse_bw_s / np.mean(stride_s) == pytest.approx(1.0, abs=0.05)


def test_figure_shows_both_feet_with_units_and_the_marked_values(walk: RolloutLog) -> None:
    forces = log_stance_forces(walk)
    fig = plot_ground_reaction(walk, forces)
    axes = fig.axes
    assert len(axes) == 2
    assert axes[-1].get_xlabel().startswith("stance [%]")
    for foot, ax in enumerate(axes):
        assert ax.get_ylabel() == "vertical GRF [body weights]"
        peaks = stance_force_peaks(forces.mean_bw(foot))
        labels = [t.get_text() for t in ax.texts]
        assert labels == [f"{v:.2f} BW" for v in peaks]
        title = ax.get_title(loc="left")
        assert title.startswith(f"{C.LEGS[foot].capitalize()} foot")
        assert f"trough {peaks.trough:.2f} BW" in title
        # Three human target boxes per panel, at issue 15's ranges.
        boxes = sorted(
            (p.get_x(), p.get_y(), p.get_x() + p.get_width(), p.get_y() + p.get_height())
            for p in ax.patches
        )
        np.testing.assert_allclose(
            boxes, [(20, 1.0, 30, 1.3), (45, 0.6, 55, 0.9), (70, 1.0, 80, 1.3)]
        )
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "issue 15" in legend and "Perry & Burnfield 2010" in legend and "Winter 2009" in legend
    assert f"1 BW = {forces.body_weight_n:.1f} N" in fig.texts[0].get_text()


def test_plot_log_writes_ground_reaction_png(logs: dict[str, Path], tmp_path: Path) -> None:
    assert "ground_reaction" in FIGURE_NAMES
    result = plot_log(logs["walk"], tmp_path, dpi=DPI)
    assert "ground_reaction" not in result.skipped
    (png,) = result.figures["ground_reaction"]
    assert png == tmp_path / "ground_reaction.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = mpimg.imread(png)
    assert image.shape[0] > 800 and image.shape[1] > 800
    assert float(image[..., :3].std()) > 0.05  # a drawing, not a flat fill


def test_a_log_too_short_is_skipped_with_the_reason(logs: dict[str, Path], tmp_path: Path) -> None:
    short = load_log(logs["short"])
    with pytest.raises(NotEnoughDataError, match="too few complete strides"):
        log_stance_forces(short)
    result = plot_log(short, tmp_path, dpi=DPI)
    reason = result.skipped["ground_reaction"]
    assert "too few complete strides" in reason and "left foot" in reason
    assert f"need {SKIP_STRIDES + MIN_STANCES}" in reason and "1.00 s" in reason
    assert not (tmp_path / "ground_reaction.png").exists()


def test_a_log_without_its_model_is_skipped_with_the_reason(
    logs: dict[str, Path], tmp_path: Path
) -> None:
    # The short log draws fastest; the body weight is looked for before the strides.
    unweighed = dataclasses.replace(load_log(logs["short"]), attachments=())
    result = plot_log(unweighed, tmp_path, dpi=DPI)
    assert "no model attachment 'biped.xml'" in result.skipped["ground_reaction"]
    assert "body weight is unknown" in result.skipped["ground_reaction"]
    assert "ground_reaction" not in result.figures
