"""Tests on real rollout logs: the phase data set (ca_biped.analysis.dataset), the
classification protocol and its report (ca_biped.analysis.classification,
ca_biped.analysis.classification_report, ca_biped.figures.classification), and the
``ca-biped classify`` / ``ca-biped dataset`` commands (ca_biped.cli.classify, ca_biped.cli.dataset).

A module fixture runs four short rollouts through ``ca-biped dataset`` (two processes);
everything else reads those logs, which is why these tests share one file. Tests that need
no rollout live in the file of their module (test_metrics.py, test_model_selection.py,
test_preprocessing.py, test_training_set.py).
"""

from __future__ import annotations

import argparse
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
from mcap.writer import Writer

from ca_biped.analysis.classification import (
    CLASSIFIERS,
    ClassificationResult,
    ClassifyOptions,
    ClassifyWarning,
    run_classification,
)
from ca_biped.analysis.classification_report import REPORT_NAME, format_table, write_report
from ca_biped.analysis.dataset import PhaseDataset, PhaseDataWarning, build_phase_dataset
from ca_biped.analysis.gait_events import detect_gait_events
from ca_biped.analysis.model_selection import ELMGrid
from ca_biped.cli import dataset as dataset_cli
from ca_biped.cli.main import main
from ca_biped.exceptions import ConfigError, LogFormatError, NotEnoughDataError
from ca_biped.figures.classification import write_figures
from ca_biped.logs.reader import load_log
from ca_biped.logs.writer import PROFILE, TOPIC_ROBOT_STATE
from ca_biped.studies.training_set import MANIFEST_NAME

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
    assert main([*args, "--max-slope", "2", "--workers", "2"]) == 0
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


def test_dataset_command_refuses_to_overwrite(log_dir: Path, capsys: Any) -> None:
    args = ["dataset", "--out", str(log_dir), "--count", "4", "--duration", "7"]
    assert main([*args, "--max-slope", "2"]) == 2
    assert "already exists" in capsys.readouterr().err


def test_jobs_is_a_deprecated_alias_of_workers(capsys: Any) -> None:
    parser = argparse.ArgumentParser(prog="ca-biped dataset")
    dataset_cli.add_arguments(parser)
    assert parser.parse_args(["--out", "x"]).workers == 2
    assert parser.parse_args(["--out", "x", "--workers", "3"]).workers == 3
    assert capsys.readouterr().err == ""
    assert parser.parse_args(["--out", "x", "--jobs", "3"]).workers == 3
    assert "--jobs is deprecated; use --workers" in capsys.readouterr().err
    assert "deprecated alias of --workers" in parser.format_help()


def test_dataset_command_names_a_bad_worker_count(tmp_path: Path, capsys: Any) -> None:
    args = ["dataset", "--out", str(tmp_path), "--count", "2", "--duration", "1"]
    assert main([*args, "--workers", "0"]) == 2
    assert "workers = 0 is out of range" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # refused before any rollout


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
    import ca_biped.analysis.classification as classification

    seen: list[set[int]] = []
    original = classification.select_elm_hyperparameters

    def spy(X: Any, y: Any, groups: Any, *args: Any, **kwargs: Any) -> Any:
        seen.append(set(np.asarray(groups).tolist()))
        return original(X, y, groups, *args, **kwargs)

    monkeypatch.setattr(classification, "select_elm_hyperparameters", spy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ClassifyWarning)
        out = run_classification(dataset, ClassifyOptions(folds=2, classifiers=("elm",), **FAST))
    assert len(seen) == len(out.splits) == 2
    for groups, split in zip(seen, out.splits, strict=True):
        assert not groups & set(split.test_groups)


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


def test_the_table_lists_every_classifier_and_target(result: ClassificationResult) -> None:
    table = format_table(result.report)
    for fs, fs_report in result.report["feature_sets"].items():
        for c in fs_report["classifiers"].values():
            assert re.search(rf"^{re.escape(fs)} +{re.escape(c['label'])} ", table, re.M)
    assert table.count("\ntarget ") == len(result.report["targets"]) > 0


def test_figures_are_drawn_again_from_a_saved_report(
    result: ClassificationResult, tmp_path: Path
) -> None:
    saved = write_report(result.report, tmp_path / "first")
    report = json.loads(saved.read_text())
    assert report["feature_sets"].keys() == result.report["feature_sets"].keys()
    written = write_figures(report, tmp_path / "again")
    names = {p.name for p in written}
    assert {"fig2_accuracy.png", "elm_speed_accuracy.png"} <= names
    assert {"confusion_kinematic_contacts.png", "confusion_events_kinematic.png"} <= names
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in written)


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
