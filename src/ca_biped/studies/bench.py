"""``ca-biped bench``: every performance figure of the project, measured in one run.

Timings on a shared machine drift from run to run; ratios measured side by side do not,
so each throughput is measured interleaved with the bare-physics reference (bare, loop,
bare, loop, ...) and reported as the median of the per-pair ratios, besides the medians of
the raw figures.

Figures: bare ``mj_step`` throughput (the reference, 1.0); the closed loop without
logging (:func:`ca_biped.run.loop.run_loop` with no observer: the loop every rollout and
study runs, nothing added), with MCAP logging at the default rate and at full rate; the
logging overhead at the default rate, ``closed loop / logged - 1`` from interleaved pairs
of equal simulated length; the real-time factor of the default rollout; log size per
simulated minute; the reader's throughput; ELM vs RBF SVM vs linear training/prediction
time and accuracy on one data set; the wall time of a Floquet computation and of the slope
sweep with 1 and N workers (``--workers``, default the usable cores). The command line is
:mod:`ca_biped.cli.bench`.

``--quick`` shortens everything so the whole command takes well under a minute (CI runs
it, asserting only that every figure is produced, never a timing).
"""

from __future__ import annotations

import os
import platform
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

import mujoco
import numpy as np

from ca_biped import __version__
from ca_biped.control.config import load_controller_config
from ca_biped.control.walking import CAWalkingController
from ca_biped.exceptions import SimulationDivergedError
from ca_biped.run.loop import run_loop
from ca_biped.sim.model import build_model
from ca_biped.sim.simulation import Simulation
from ca_biped.studies.parallel import validate_workers

__all__ = [
    "LOGGING_OVERHEAD_MAX",
    "bare_steps_per_s",
    "closed_loop_steps_per_s",
    "format_table",
    "logging_overhead",
    "machine_info",
    "run_benchmarks",
]

#: Target: logging at the default rate adds at most this fraction of the closed loop's time.
LOGGING_OVERHEAD_MAX: Final = 0.25


def machine_info() -> dict[str, Any]:
    """CPU model, cores and library versions of this machine."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "ca_biped": __version__,
    }


def bare_steps_per_s(steps: int) -> float:
    """Batched ``mj_step`` on the default model standing from its keyframe [steps/s]."""
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    start = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return steps / (time.perf_counter() - start)


def closed_loop_steps_per_s(seconds: float) -> float:
    """Walking closed loop (CA + references + PD + balance), no logging [steps/s].

    The one stepping loop with no observer, so the figure is what every rollout and study
    pays before it adds a log or a recorder (its fall check included). A fall ends the run
    early; the figure is the steps taken over the time they took either way.

    Raises:
        SimulationDivergedError: The walk diverged (its timing would mean nothing).
    """
    sim = Simulation()
    controller = CAWalkingController(load_controller_config())
    controller.reset(sim, np.random.default_rng(0))
    start = time.perf_counter()
    outcome = run_loop(sim, controller, seconds)
    elapsed = time.perf_counter() - start
    if outcome.termination == "diverged":
        raise SimulationDivergedError(outcome.duration_s, outcome.reason)
    return outcome.steps / elapsed


def _logged_rate(seconds: float, log_rate_hz: float | None, folder: Path) -> tuple[float, int]:
    """A logged default rollout [steps/s] and its file size [bytes]."""
    from ca_biped.run.rollout import RolloutOptions, run_rollout

    path = folder / f"bench_{log_rate_hz}.mcap"
    options = RolloutOptions(
        duration_s=seconds, log_rate_hz=log_rate_hz, log_path=path, overwrite=True
    )
    start = time.perf_counter()
    result = run_rollout(options)
    elapsed = time.perf_counter() - start
    steps = round(result.duration_s / 0.001)
    return steps / elapsed, result.log_bytes


def _paired(
    reference: Callable[[], float], measured: Callable[[], float], repeats: int
) -> dict[str, float]:
    """Interleave reference and measured; medians of both and of the per-pair ratio."""
    refs, values, ratios = [], [], []
    for _ in range(repeats):
        r = reference()
        v = measured()
        refs.append(r)
        values.append(v)
        ratios.append(v / r)
    return {
        "reference_steps_per_s": statistics.median(refs),
        "steps_per_s": statistics.median(values),
        "ratio": statistics.median(ratios),
    }


def logging_overhead(seconds: float, folder: Path, repeats: int) -> dict[str, float]:
    """What logging at the default rate costs: ``closed loop / logged - 1`` [fraction].

    Interleaved pairs of the same simulated length (closed loop, then the logged default
    rollout, :func:`_logged_rate`); the figure is the median of the per-pair ratios, so a
    slow phase of a shared machine hits both halves of a pair. The logged side includes what
    a logged rollout adds: its stride counter and the log's start and finish (about 1 % of a
    60 s rollout).

    Returns:
        ``overhead`` (the median), the medians of both throughputs [steps/s] and the pairs.
    """
    ratios, loops, logged = [], [], []
    for _ in range(repeats):
        loop = closed_loop_steps_per_s(seconds)
        rate, _ = _logged_rate(seconds, 100.0, folder)
        loops.append(loop)
        logged.append(rate)
        ratios.append(loop / rate - 1.0)
    return {
        "overhead": statistics.median(ratios),
        "closed_loop_steps_per_s": statistics.median(loops),
        "logged_steps_per_s": statistics.median(logged),
        "pairs": repeats,
    }


def _reader_throughput(path: Path, repeats: int) -> dict[str, float]:
    from ca_biped.logs.reader import load_log

    times = []
    log = None
    for _ in range(repeats):
        start = time.perf_counter()
        log = load_log(path)
        times.append(time.perf_counter() - start)
    assert log is not None
    elapsed = statistics.median(times)
    messages = sum(log.message_counts.values())
    return {
        "messages_per_s": messages / elapsed,
        "samples_per_s": log.n_samples / elapsed,
        "seconds": elapsed,
        "messages": messages,
    }


def _classifier_timings(folder: Path, quick: bool) -> list[dict[str, Any]]:
    """ELM vs RBF SVM vs the paper's linear regression on one data set from rollouts.

    Train on the first rollouts, test on the last one (a held-out rollout); the same
    standardised features for every classifier. The SVM needs scikit-learn (the optional
    ``baselines`` extra); without it that row is left out.
    """
    from ca_biped.analysis.dataset import build_phase_dataset
    from ca_biped.analysis.elm import ELMClassifier, LeastSquaresClassifier
    from ca_biped.analysis.preprocessing import fit_standardiser
    from ca_biped.run.rollout import RolloutOptions, run_rollout

    paths = []
    for i, slope in enumerate((0.0, -1.0, 1.0, -0.5)):
        path = folder / f"cls_{i}.mcap"
        duration = 8.0 if quick else 20.0
        run_rollout(RolloutOptions(duration_s=duration, slope_deg=slope, log_path=path))
        paths.append(path)
    data = build_phase_dataset(paths)
    X = data.features()
    y = data.ca_label
    test = data.group == data.group.max()
    scaler = fit_standardiser(X[~test])
    X_train, X_test = scaler.transform(X[~test]), scaler.transform(X[test])
    y_train, y_test = y[~test], y[test]
    models: list[tuple[str, Any, str]] = [
        ("ELM (400 sigmoid nodes)", ELMClassifier(400, "sigmoid", 1e3, random_state=0), ""),
        ("linear regression (paper)", LeastSquaresClassifier(), "reported"),
    ]
    try:
        from sklearn.svm import SVC

        models.insert(1, ("RBF SVM", SVC(), "ELM >= 20x faster"))
    except ImportError:  # pragma: no cover - the baselines extra is not installed
        pass
    out = []
    for name, model, target in models:
        start = time.perf_counter()
        model.fit(X_train, y_train)
        train_s = time.perf_counter() - start
        start = time.perf_counter()
        predicted = model.predict(X_test)
        predict_s = time.perf_counter() - start
        out.append(
            {
                "name": name,
                "train_s": train_s,
                "predict_s": predict_s,
                "accuracy": float(np.mean(predicted == y_test)),
                "train_samples": len(y_train),
                "target": target,
            }
        )
    return out


def _stability_timings(quick: bool, workers: int) -> list[dict[str, Any]]:
    """Wall time of one Floquet computation and of a slope sweep with 1 and ``workers``."""
    from ca_biped.studies.gait_floquet import gait_floquet
    from ca_biped.studies.stride_map import StrideMap, find_gait_fixed_point
    from ca_biped.studies.sweeps import sweep_slopes

    eps = (1e-3,) if quick else (1e-4, 3e-4, 1e-3)
    slopes = (0.0, 1.0) if quick else tuple(range(-8, 9))
    stride_map = StrideMap(settle_strides=5 if quick else 20)
    settled = find_gait_fixed_point(stride_map, max_iter=3 if quick else 60)
    counts = (1, workers) if workers > 1 else (1,)
    out = []
    for n in counts:
        start = time.perf_counter()
        gait_floquet(stride_map, settled.x_star, eps, workers=n)
        out.append(
            {
                "name": f"one Floquet computation ({len(eps)} sizes), {n} worker(s)",
                "seconds": time.perf_counter() - start,
                "workers": n,
            }
        )
    for n in counts:
        start = time.perf_counter()
        sweep_slopes(
            slopes,
            strides=5 if quick else 30,
            floquet=not quick,
            eps_values=eps,
            max_iter=3 if quick else 60,
            workers=n,
        )
        out.append(
            {
                "name": f"slope sweep ({len(slopes)} slopes), {n} worker(s)",
                "seconds": time.perf_counter() - start,
                "workers": n,
                "target": "2 workers >= 1.7x faster" if n == 2 else "",
            }
        )
    return out


def run_benchmarks(
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
    workers: int = 2,
) -> dict[str, Any]:
    """Measure every figure; returns a JSON-serialisable dict.

    Args:
        quick: Short runs (a smoke test: every figure, no meaningful timing).
        progress: Called with the name of each stage as it starts.
        workers: The parallel figures are timed with 1 and this many processes (>= 1).
    """
    workers = validate_workers(workers)
    say = progress or (lambda _msg: None)
    repeats = 3 if quick else 7
    bare_steps = 5_000 if quick else 40_000
    loop_s = 2.0 if quick else 20.0
    log_s = 3.0 if quick else 60.0
    out: dict[str, Any] = {"machine": machine_info(), "quick": quick}

    say("bare physics")
    bare = [bare_steps_per_s(bare_steps) for _ in range(repeats)]
    out["bare"] = {"steps_per_s": statistics.median(bare), "repeats": repeats}

    def reference() -> float:
        return bare_steps_per_s(bare_steps)

    say("closed loop")
    out["closed_loop"] = _paired(reference, lambda: closed_loop_steps_per_s(loop_s), repeats)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, rate in (("logged_default", 100.0), ("logged_full", None)):
            say(f"closed loop + MCAP ({name})")
            sizes: list[int] = []

            def logged(rate: float | None = rate, sizes: list[int] = sizes) -> float:
                steps_per_s, size = _logged_rate(log_s, rate, folder)
                sizes.append(size)
                return steps_per_s

            entry = _paired(reference, logged, max(1, repeats // 2))
            entry["mb_per_sim_minute"] = statistics.median(sizes) / 1e6 * 60.0 / log_s
            out[name] = entry
        say("logging overhead (closed loop vs logged default, paired)")
        pairs = logging_overhead(log_s, folder, repeats)
        out["logging_overhead"] = pairs.pop("overhead")
        out["logging_overhead_pairs"] = pairs
        # Real-time factor of the default rollout (logging at the default rate).
        out["real_time_factor"] = out["logged_default"]["steps_per_s"] * 0.001
        say("log reader")
        out["reader"] = _reader_throughput(folder / "bench_None.mcap", repeats)
        say("ELM vs SVM vs linear")
        out["classifiers"] = _classifier_timings(folder, quick)
    say("stability timings")
    out["stability"] = _stability_timings(quick, workers)
    out["targets"] = {
        "closed_loop_ratio_min": 0.50,
        "logged_default_ratio_min": 0.40,
        "logging_overhead_max": LOGGING_OVERHEAD_MAX,
        "mb_per_sim_minute_max": 5.0,
        "elm_speedup_over_svm_min": 20.0,
        "stability_two_worker_speedup_min": 1.7,
    }
    return out


def format_table(results: dict[str, Any]) -> str:
    """The results as a Markdown table."""
    m = results["machine"]
    bare = results["bare"]["steps_per_s"]
    rows = [
        ("bare physics (`mj_step`, batched)", f"{bare:,.0f} steps/s", "1.00", "reference"),
    ]
    for key, label, target in (
        ("closed_loop", "closed loop, no logging", ">= 0.50"),
        ("logged_default", "closed loop + MCAP, default rate", ">= 0.40"),
        ("logged_full", "closed loop + MCAP, full rate", "reported"),
    ):
        e = results[key]
        rows.append((label, f"{e['steps_per_s']:,.0f} steps/s", f"{e['ratio']:.2f}", target))
    pairs = results["logging_overhead_pairs"]
    rows.append(
        (
            "logging overhead, default rate (closed loop / logged - 1, paired)",
            f"{100 * results['logging_overhead']:.1f} % ({pairs['closed_loop_steps_per_s']:,.0f}"
            f" vs {pairs['logged_steps_per_s']:,.0f} steps/s, {pairs['pairs']} pairs)",
            "",
            f"<= {100 * results['targets']['logging_overhead_max']:.0f} %",
        )
    )
    rows.append(
        (
            "real-time factor, default rollout",
            f"{results['real_time_factor']:.1f} x",
            "",
            "reported",
        )
    )
    for key, label, target in (
        ("logged_default", "log size, default rate", "<= 5 MB"),
        ("logged_full", "log size, full rate", "reported"),
    ):
        rows.append((label, f"{results[key]['mb_per_sim_minute']:.2f} MB/sim-min", "", target))
    r = results["reader"]
    rows.append(
        (
            "reading a log back",
            f"{r['messages_per_s']:,.0f} msg/s, {r['samples_per_s']:,.0f} samples/s",
            "",
            "reported",
        )
    )
    for entry in results.get("classifiers", []):
        rows.append(
            (
                f"{entry['name']}: train / predict",
                f"{entry['train_s']:.3f} s / {entry['predict_s']:.3f} s, "
                f"acc {100 * entry['accuracy']:.1f} %",
                "",
                entry.get("target", "reported"),
            )
        )
    for entry in results.get("stability", []):
        rows.append((entry["name"], f"{entry['seconds']:.1f} s", "", entry.get("target", "")))
    head = (
        f"Machine: {m['cpu']}, {m['cores']} cores; Python {m['python']}, MuJoCo {m['mujoco']}, "
        f"numpy {m['numpy']}; ca-biped {m['ca_biped']}"
        + (" (quick mode)" if results.get("quick") else "")
    )
    lines = [
        head,
        "",
        "| figure | measured | ratio to bare | target |",
        "| --- | --- | --- | --- |",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    return "\n".join(lines)
