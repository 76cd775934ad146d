"""Tests of the phase data set (ca_biped.analysis.dataset), the classification protocol and
report (ca_biped.analysis.classify), and the ``ca-biped classify`` / ``ca-biped dataset`` commands.

A module fixture runs four short rollouts through ``ca-biped dataset`` (two processes);
everything else reads those logs.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.writer import Writer

from ca_biped.analysis.classify import (
    CLASSIFIERS,
    REPORT_NAME,
    ClassificationResult,
    ClassifyOptions,
    ClassifyWarning,
    ELMGrid,
    fit_standardiser,
    run_classification,
    score_labels,
    select_elm_hyperparameters,
)
from ca_biped.analysis.dataset import (
    MANIFEST_NAME,
    PhaseDataset,
    PhaseDataWarning,
    build_phase_dataset,
    group_k_fold,
    plan_training_set,
)
from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.cli.main import main
from ca_biped.exceptions import ConfigError, LogFormatError, NotEnoughDataError
from ca_biped.logs.reader import load_log
from ca_biped.logs.writer import PROFILE, TOPIC_ROBOT_STATE

ROOT = Path(__file__).resolve().parents[1]
# A grid and settings small enough for the 2-core test machine.
TINY_GRID = ELMGrid(n_hidden=(40, 80), activation=("sigmoid",), C=(1e3,))
FAST = {"elm_grid": TINY_GRID, "inner_folds": 2, "speed_sweep": False}
TINY_CLI = ["--elm-hidden", "40,80", "--elm-activation", "sigmoid", "--elm-c", "1e3"]


@pytest.fixture(scope="module")
def log_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Four 7 s rollouts of the training-set generator, run over two processes."""
    folder = tmp_path_factory.mktemp("training_set")
    args = ["dataset", "--out", str(folder), "--count", "4", "--duration", "7"]
    assert main([*args, "--max-slope", "2", "--jobs", "2"]) == 0
    return folder


@pytest.fixture(scope="module")
def logs(log_dir: Path) -> list[Path]:
    return sorted(log_dir.glob("*.mcap"))


@pytest.fixture(scope="module")
def dataset(logs: list[Path]) -> PhaseDataset:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhaseDataWarning)  # falls are reported, not errors
        return build_phase_dataset(logs)


@pytest.fixture(scope="module")
def result(dataset: PhaseDataset) -> ClassificationResult:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClassifyWarning)
        return run_classification(
            dataset,
            ClassifyOptions(folds=2, with_contacts=True, **FAST | {"speed_sweep": True}),
        )


def _quiet_dataset(logs: list[Any]) -> PhaseDataset:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhaseDataWarning)
        return build_phase_dataset(logs)


# ----------------------------------------------------------------------------- training set


def test_dataset_command_writes_distinct_rollouts_and_a_manifest(
    log_dir: Path, logs: list[Path]
) -> None:
    assert len(logs) == 4
    manifest = json.loads((log_dir / MANIFEST_NAME).read_text())
    runs = manifest["rollouts"]
    assert sorted(Path(r["path"]).name for r in runs) == [p.name for p in logs]
    assert manifest["failed"] == []
    slopes = [r["slope_deg"] for r in runs]
    assert len(set(slopes)) == 4 and all(abs(s) <= 2.0 for s in slopes)
    for run in runs:
        log = load_log(run["path"])
        assert log.run["slope_deg"] == run["slope_deg"]
        assert log.termination == run["termination"]


def test_plan_spreads_slopes_and_pushes(tmp_path: Path) -> None:
    plan = plan_training_set(tmp_path, 12, duration_s=20.0, seed=3)
    slopes = np.array([o.slope_deg for o in plan])
    # One slope per stratum of [-4, 4]: all distinct and covering the range.
    strata = np.floor((slopes + 4.0) / (8.0 / 12)).astype(int)
    assert sorted(strata.tolist()) == list(range(12))
    pushes = [o.push for o in plan if o.push is not None]
    assert len(pushes) == 6
    for push in pushes:
        assert 50.0 <= abs(push.force_n) <= 100.0
        assert 5.0 <= push.start_s <= 15.0 and push.duration_s == 0.2
    assert len({o.log_path for o in plan}) == 12
    assert [o.seed for o in plan] == list(range(3, 15))
    again = plan_training_set(tmp_path, 12, duration_s=20.0, seed=3)
    assert [o.to_dict() for o in again] == [o.to_dict() for o in plan]
    other = plan_training_set(tmp_path, 12, duration_s=20.0, seed=4)
    assert [o.slope_deg for o in other] != slopes.tolist()
    with pytest.raises(ConfigError, match="count"):
        plan_training_set(tmp_path, 0)
    with pytest.raises(ConfigError, match="speed class 'Jogging'"):
        plan_training_set(tmp_path, 2, speed_classes=("Jogging",))


def test_dataset_command_refuses_to_overwrite(log_dir: Path, capsys: Any) -> None:
    args = ["dataset", "--out", str(log_dir), "--count", "4", "--duration", "7"]
    assert main([*args, "--max-slope", "2"]) == 2
    assert "already exists" in capsys.readouterr().err


# ----------------------------------------------------------------------------- data set


def test_features_mirror_the_legs_and_labels_are_the_ca_sub_phases(
    logs: list[Path], dataset: PhaseDataset
) -> None:
    assert len(dataset.rollouts) == 4 and dataset.n_groups == 4
    for g, path in enumerate(logs):
        log = load_log(path)
        info = dataset.rollouts[g]
        assert info.path == str(path) and info.logged_samples == log.n_samples
        has_code = np.all(log.ca_code >= 0, axis=1)
        assert info.no_ca_code == int(np.count_nonzero(~has_code))
        assert info.used_samples == int(np.count_nonzero(has_code))
        q, dq = log.joint_positions[has_code], log.joint_velocities[has_code]
        for leg, (this, other) in enumerate(
            ((slice(0, 3), slice(3, 6)), (slice(3, 6), slice(0, 3)))
        ):
            rows = (dataset.group == g) & (dataset.leg == leg)
            expected = np.hstack([q[:, this], q[:, other], dq[:, this], dq[:, other]])
            np.testing.assert_array_equal(dataset.kinematic[rows], expected)
            np.testing.assert_array_equal(dataset.ca_label[rows], log.ca_code[has_code, leg] & 7)
            np.testing.assert_array_equal(
                dataset.contacts[rows], log.foot_in_contact[has_code][:, [leg, 1 - leg]]
            )
    assert dataset.features(with_contacts=True).shape == (dataset.n_samples, 14)
    assert dataset.select_leg("right").n_samples == int(np.count_nonzero(dataset.leg == 1))


def test_event_labels_put_each_heel_strike_at_phase_zero(
    logs: list[Path], dataset: PhaseDataset
) -> None:
    checked = 0
    for g, path in enumerate(logs):
        log = load_log(path)
        for leg in range(2):
            events = detect_gait_events(log.time_s, log.foot_normal_force[:, leg])
            rows = (dataset.group == g) & (dataset.leg == leg)
            time, labels = dataset.time_s[rows], dataset.event_label[rows]
            strikes = events.heel_strikes_s
            assert dataset.rollouts[g].heel_strikes[leg] == strikes.size
            if strikes.size < 2:
                assert np.all(labels == -1)
                continue
            for strike, stride in zip(strikes[:-1], np.diff(strikes), strict=True):
                # The first sample at or after a heel strike is in IC unless the stride is so
                # short that IC (2 % of it) ends before the next sample; then it is in LR.
                first = int(np.searchsorted(time, strike))
                in_ic = time[first] - strike < 0.02 * stride
                assert labels[first] == (0 if in_ic else 1), (path.name, leg, strike)
                assert labels[first - 1] == (7 if strike > strikes[0] else -1)
                checked += int(in_ic)
            # Outside complete strides: unlabelled, and counted.
            outside = (time < strikes[0]) | (time >= strikes[-1])
            assert np.all(labels[outside] == -1) and np.all(labels[~outside] >= 0)
            assert dataset.rollouts[g].event_unlabelled[leg] == int(np.count_nonzero(outside))
            # Labels run through the stride in order: 0, 1, ..., 7 between two strikes.
            inside = labels[(time >= strikes[0]) & (time < strikes[1])]
            assert np.all(np.diff(inside) >= 0) and inside[-1] == 7
    assert checked >= 4, "the rollouts walked too little to test heel strikes"


# ----------------------------------------------------------------------------- splits


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(0, 9), min_size=2, max_size=80).filter(lambda g: len(set(g)) >= 2),
    st.integers(2, 10),
    st.one_of(st.none(), st.integers(0, 1000)),
)
def test_grouped_splits_never_share_a_rollout(
    groups: list[int], n_splits: int, seed: int | None
) -> None:
    labels = np.array(groups)
    n_groups = len(set(groups))
    if n_splits > n_groups:
        with pytest.raises(ConfigError, match="n_splits"):
            group_k_fold(labels, n_splits, seed=seed)
        return
    splits = group_k_fold(labels, n_splits, seed=seed)
    assert len(splits) == n_splits
    tested = np.concatenate([s.test_index for s in splits])
    assert sorted(tested.tolist()) == list(range(labels.size))  # each sample tested once
    for split in splits:
        assert split.test_index.size > 0
        assert not set(labels[split.train_index]) & set(labels[split.test_index])
        assert set(labels[split.test_index]) == set(split.test_groups)
        assert split.train_index.size + split.test_index.size == labels.size


def test_grouped_splits_need_two_rollouts() -> None:
    with pytest.raises(NotEnoughDataError, match="single rollout"):
        group_k_fold(np.zeros(10), 2)


# ----------------------------------------------------------------------------- metrics


def test_scores_are_consistent_and_match_scikit_learn() -> None:
    metrics = pytest.importorskip("sklearn.metrics", reason="cross-check needs scikit-learn")
    rng = np.random.default_rng(0)
    truth = rng.integers(0, 7, 500)  # class 7 never true ...
    predicted = np.where(rng.uniform(size=500) < 0.7, truth, rng.integers(0, 8, 500))
    scores = score_labels(truth, predicted)
    assert scores.accuracy == pytest.approx(np.trace(scores.confusion) / scores.confusion.sum())
    assert scores.confusion.sum() == scores.n == 500
    assert scores.macro_f1 == pytest.approx(metrics.f1_score(truth, predicted, average="macro"))
    np.testing.assert_allclose(
        scores.recall[:7],
        metrics.recall_score(truth, predicted, labels=list(range(7)), average=None),
    )
    assert np.isnan(scores.recall[7])  # ... so its recall is undefined
    with pytest.raises(ValueError, match="label -1"):
        score_labels([0, -1], [0, 1])


def test_standardiser_handles_constant_columns() -> None:
    X = np.array([[1.0, 5.0], [3.0, 5.0]])
    scaler = fit_standardiser(X)
    np.testing.assert_allclose(scaler.transform(X), [[-1.0, 0.0], [1.0, 0.0]])


# ----------------------------------------------------------------------------- classification


def test_report_numbers_are_consistent(result: ClassificationResult) -> None:
    report, data = result.report, result.dataset
    for fs, fs_report in report["feature_sets"].items():
        for name, c in fs_report["classifiers"].items():
            predicted = result.predictions[fs][name]
            truth = data.event_label if name == "elm_events" else data.ca_label
            key = "vs_events" if name == "elm_events" else "vs_ca"
            made = predicted >= 0
            confusion = np.array(c[key]["confusion"])
            assert confusion.sum() == c[key]["n"] == np.count_nonzero(made)
            assert c[key]["accuracy"] == pytest.approx(np.trace(confusion) / confusion.sum())
            assert c[key]["accuracy"] == pytest.approx(np.mean(predicted[made] == truth[made]))
            if name != "elm_events":
                assert made.all()  # every sample has exactly one held-out prediction
                labelled = data.event_label >= 0
                assert c["vs_events"]["n"] == np.count_nonzero(labelled)
            tested = sum(f["n_test"] for f in c["per_fold"])
            assert tested == np.count_nonzero(made)
    ca = report["ca_vs_events"]["all"]
    labelled = data.event_label >= 0
    assert ca["accuracy"] == pytest.approx(
        np.mean(data.ca_label[labelled] == data.event_label[labelled])
    )
    assert report["dataset"]["event_unlabelled_dropped"] == np.count_nonzero(~labelled)
    assert set(report["feature_sets"]) == {"kinematic", "kinematic+contacts"}
    assert set(report["feature_sets"]["kinematic"]["classifiers"]) == {*CLASSIFIERS, "elm_events"}
    elm = report["feature_sets"]["kinematic"]["classifiers"]["elm"]["vs_ca"]["accuracy"]
    assert report["targets"]["elm_vs_ca_accuracy"]["value"] == elm
    elm_folds = report["feature_sets"]["kinematic"]["classifiers"]["elm"]["per_fold"]
    assert all(f["search_s"] > 0.0 and f["fit_s"] > 0.0 for f in elm_folds)
    sweep = report["feature_sets"]["kinematic"]["speed_sweep"]
    assert [p["n_hidden"] for p in sweep["elm"]] == sorted(p["n_hidden"] for p in sweep["elm"])


def test_folds_hold_out_whole_rollouts(result: ClassificationResult) -> None:
    folds = result.report["folds"]
    held = [name for f in folds for name in f["test_rollouts"]]
    names = sorted(Path(r.path).name for r in result.dataset.rollouts)
    assert sorted(held) == names  # each rollout held out exactly once
    for fold, split in zip(folds, result.splits, strict=True):
        assert not set(fold["test_rollouts"]) & set(fold["train_rollouts"])
        assert fold["n_test"] == split.test_index.size


def test_the_hyper_parameter_search_sees_training_rollouts_only(
    dataset: PhaseDataset, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ca_biped.analysis.classify as classify

    seen: list[set[int]] = []
    original = classify.select_elm_hyperparameters

    def spy(X: Any, y: Any, groups: Any, *args: Any, **kwargs: Any) -> Any:
        seen.append(set(np.asarray(groups).tolist()))
        return original(X, y, groups, *args, **kwargs)

    monkeypatch.setattr(classify, "select_elm_hyperparameters", spy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClassifyWarning)
        out = run_classification(dataset, ClassifyOptions(folds=2, classifiers=("elm",), **FAST))
    assert len(seen) == len(out.splits) == 2
    for groups, split in zip(seen, out.splits, strict=True):
        assert not groups & set(split.test_groups)


def test_selection_prefers_fewest_hidden_nodes_among_ties() -> None:
    rng = np.random.default_rng(1)
    X = rng.normal(size=(300, 2))
    y = (X[:, 0] > 0).astype(int) + 2 * (X[:, 0] > 5)  # separable by one feature
    X[:, 0] *= 10.0  # well separated: every candidate is right
    groups = np.repeat([0, 1, 2], 100)
    grid = ELMGrid(n_hidden=(60, 20, 40), activation=("sigmoid",), C=(1e3,), tolerance=0.01)
    chosen = select_elm_hyperparameters(X, y, groups, grid, inner_folds=3)
    assert chosen.inner_folds == 3 and len(chosen.points) == 3
    assert chosen.chosen["n_hidden"] == 20
    single = select_elm_hyperparameters(X, y, np.zeros(300), grid)
    assert single.inner_folds == 0 and "no inner cross-validation" in single.note


def test_classify_command_end_to_end(log_dir: Path, tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "classify"
    args = ["classify", str(log_dir), "--out", str(out), "--folds", "2", "--inner-folds", "2"]
    assert main([*args, *TINY_CLI]) == 0
    captured = capsys.readouterr()
    assert "ELM" in captured.out and "CA vs events" in captured.out
    report = json.loads((out / REPORT_NAME).read_text())
    assert report["options"]["folds_used"] == 2
    assert report["dataset"]["n_rollouts"] == 4
    for name in ("confusion_kinematic", "confusion_events_kinematic", "fig2_accuracy"):
        png = (out / f"{name}.png").read_bytes()
        assert png.startswith(b"\x89PNG") and len(png) > 5000
    assert (out / "elm_speed_accuracy.png").is_file()
    for c in report["feature_sets"]["kinematic"]["classifiers"].values():
        scores = c["vs_ca"] or c["vs_events"]
        confusion = np.array(scores["confusion"])
        assert scores["accuracy"] == pytest.approx(np.trace(confusion) / confusion.sum())


# ----------------------------------------------------------------------------- bad input


def test_no_logs_is_an_error(tmp_path: Path, capsys: Any) -> None:
    with pytest.raises(NotEnoughDataError, match="no rollout logs"):
        build_phase_dataset([])
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["classify", str(empty), "--out", str(tmp_path / "o")]) == 2
    assert "holds no *.mcap" in capsys.readouterr().err


def test_a_single_rollout_cannot_be_held_out(logs: list[Path], tmp_path: Path, capsys: Any) -> None:
    single = _quiet_dataset([logs[1]])
    with pytest.raises(NotEnoughDataError, match="at least 2 rollouts"):
        run_classification(single, ClassifyOptions(**FAST))
    assert main(["classify", str(logs[1]), "--out", str(tmp_path / "o")]) == 2
    assert logs[1].name in capsys.readouterr().err
    with pytest.raises(ConfigError, match="more than the 4 rollouts"):
        run_classification(_quiet_dataset(logs), ClassifyOptions(folds=5, **FAST))


def _log_with_channels(path: Path, topics: list[str]) -> Path:
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile=PROFILE, library="test_classify")
        schema = writer.register_schema("s", "jsonschema", b"{}")
        for topic in topics:
            writer.register_channel(topic, "json", schema)
        writer.add_metadata("run", {"seed": "0"})
        writer.finish()
    return path


def test_a_log_without_the_needed_channels_is_named(logs: list[Path], tmp_path: Path) -> None:
    partial = _log_with_channels(tmp_path / "partial.mcap", [TOPIC_ROBOT_STATE])
    with pytest.raises(LogFormatError, match=r"partial\.mcap.*missing channel"):
        build_phase_dataset([logs[0], partial])
    no_ca = dataclasses.replace(
        load_log(logs[0]), ca_code=np.full_like(load_log(logs[0]).ca_code, -1)
    )
    with pytest.raises(LogFormatError, match=rf"{re.escape(logs[0].name)}.*no sample has a CA"):
        build_phase_dataset([no_ca])
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("hello")
    with pytest.raises(LogFormatError, match=r"notes\.mcap"):
        build_phase_dataset([not_mcap])


def test_non_finite_features_are_dropped_with_a_warning(logs: list[Path]) -> None:
    log = load_log(logs[1])
    velocities = np.array(log.joint_velocities)
    velocities[[10, 20, 30], 4] = np.nan
    broken = dataclasses.replace(log, joint_velocities=velocities)
    with pytest.warns(PhaseDataWarning, match=rf"{re.escape(logs[1].name)}: dropped 3 of \d+"):
        data = build_phase_dataset([broken])
    assert data.rollouts[0].non_finite == 3
    assert np.all(np.isfinite(data.kinematic))
    kept = np.all(log.ca_code >= 0, axis=1) & np.all(np.isfinite(velocities), axis=1)
    assert data.n_samples == 2 * int(np.count_nonzero(kept)) == 2 * data.rollouts[0].used_samples


def test_a_class_missing_from_training_is_reported_and_counts_as_error(
    dataset: PhaseDataset,
) -> None:
    # Relabel IC as LR everywhere except in one rollout: when it is held out, IC is missing
    # from the training rollouts.
    keep = dataset.group == 0
    labels = np.where((dataset.ca_label == 0) & ~keep, 1, dataset.ca_label)
    assert np.any(labels[keep] == 0)
    relabelled = dataclasses.replace(dataset, ca_label=labels)
    with pytest.warns(ClassifyWarning, match=r"class\(es\) IC .* missing from the training"):
        out = run_classification(
            relabelled, ClassifyOptions(folds=2, classifiers=("elm", "linear"), **FAST)
        )
    fold = next(
        f for f, s in zip(out.report["folds"], out.splits, strict=True) if 0 in s.test_groups
    )
    assert fold["classes_missing_from_training"] == {"IC": int(np.count_nonzero(labels == 0))}
    elm = out.report["feature_sets"]["kinematic"]["classifiers"]["elm"]["vs_ca"]
    assert elm["n"] == relabelled.n_samples  # nothing was dropped to flatter the score
    assert elm["per_phase"]["IC"]["recall"] == 0.0
    assert any("IC" in w for w in out.report["warnings"])


def test_without_scikit_learn_the_baselines_are_skipped(
    dataset: PhaseDataset, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "sklearn.svm", None)
    monkeypatch.setitem(sys.modules, "sklearn.linear_model", None)
    with pytest.warns(ClassifyWarning, match=r"scikit-learn is not importable.*SVM \(RBF\)"):
        out = run_classification(dataset, ClassifyOptions(folds=2, **FAST))
    ran = set(out.report["feature_sets"]["kinematic"]["classifiers"])
    assert ran == {"elm", "linear", "elm_events"}
    assert "elm_training_speedup_over_svm" not in out.report["targets"]


def test_repeated_rollouts_are_reported(logs: list[Path], tmp_path: Path) -> None:
    copy = tmp_path / "copy_of_one.mcap"
    shutil.copy(logs[1], copy)
    with pytest.warns(PhaseDataWarning, match=r"copy_of_one\.mcap share \d+ identical samples"):
        build_phase_dataset([logs[1], copy])
    with pytest.raises(ConfigError, match="given twice"):
        _quiet_dataset([logs[1], logs[1]])


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match="folds"):
        ClassifyOptions(folds=1)
    with pytest.raises(ConfigError, match="classifiers"):
        ClassifyOptions(classifiers=("knn",))
    with pytest.raises(ConfigError, match="activation"):
        ELMGrid(activation=("softplus",))
    with pytest.raises(ConfigError, match="leg"):
        ClassifyOptions(leg="middle")


def test_script_wraps_the_dataset_command() -> None:
    out = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "make_training_set.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    assert "usage: ca-biped dataset" in out.stdout and "--count N" in out.stdout
