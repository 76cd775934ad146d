"""The offline commands refuse bad options before any work (issue 14, findings 4 and 6).

``dataset``, ``classify``, ``plot``, ``report`` and ``stability`` as a new user would try
them: numbers that are nan, inf, negative, zero or huge, inputs that are missing, folders or
pipes, outputs under a file, read-only, taken by a pipe or by an earlier result. Each case
exits 2 with one error line naming the option (and its unit and range where it has them),
with no traceback, and writes nothing. Each failed before the checks: the command accepted
the value, or named a field instead of the option, or did its work first (rollouts,
reading logs, training) and failed when writing, or blocked on a pipe.

The report tests also check that figure folders derived from log names stay inside
``--out`` and never take the page's names, and that nothing is written when no log can be
read. Only :func:`tiny_log` steps the physics (one 0.4 s rollout); the other tests give the
commands files that are not logs, since every check here comes before a log is read.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest

from ca_biped.cli.main import main
from ca_biped.figures.report import REPORT_FILES, figure_dir_names

DPI = "150"  # the lowest accepted: the fastest real figures


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    """The one error line on stderr (after argparse's usage lines, if any); no traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    errors = [line for line in lines if "error:" in line]
    assert len(errors) == 1 and lines[-1] == errors[0], err
    usage = lines[:-1]
    assert not usage or (
        usage[0].startswith("usage:") and all(u.startswith(" ") for u in usage[1:])
    ), err
    return errors[0]


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    """Inputs and outputs of every kind, in ``tmp_path``: a file that is not a log, a
    folder, a named pipe."""
    made = {"text": tmp_path / "notes.mcap", "folder": tmp_path / "folder"}
    made["text"].write_text("this is not an MCAP file\n", encoding="utf-8")
    made["folder"].mkdir()
    made["pipe"] = tmp_path / "pipe"
    os.mkfifo(made["pipe"])
    return made


def _refused(
    argv: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> str:
    """Run ``argv``; check exit 2, one error line holding ``expected``, nothing written."""
    before = _tree(tmp_path)
    assert main(argv) == 2
    line = _error_line(capsys)
    assert expected in line, line
    assert _tree(tmp_path) == before, "nothing may be written"
    return line


# ----------------------------------------------------------------------------- dataset


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        (["--count", "0"], "argument --count: 0 is out of range; valid: 1 to 1000 rollouts"),
        (["--count", "5000"], "argument --count: 5000 is out of range"),
        (["--count", "1e9"], "argument --count: '1e9' is not an integer number of rollouts"),
        (["--duration", "nan"], "argument --duration: nan is out of range"),
        (["--duration", "0"], "valid: greater than 0 to 86400 s"),
        (["--duration", "1e12"], "argument --duration: 1e12 is out of range"),
        (["--max-slope", "nan"], "argument --max-slope: nan is out of range"),
        (["--max-slope", "-1"], "valid: 0 to 20 deg"),
        (["--max-slope", "90"], "argument --max-slope: 90 is out of range"),
        (["--seed", "-1"], "argument --seed: -1 is out of range; valid: >= 0"),
        (["--workers", "0"], "--workers = 0 is out of range; valid: an integer >= 1"),
        (["--workers", "-1"], "--workers = -1 is out of range"),
    ],
)
def test_dataset_names_a_bad_number(
    option: list[str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["dataset", "--out", str(tmp_path / "set"), "--count", "1", "--duration", "0.1"]
    _refused([*argv, *option], expected, tmp_path, capsys)


@pytest.mark.parametrize(
    ("where", "expected"),
    [
        ("text", "exists and is a file, not a folder"),
        ("pipe", "exists and is a named pipe, not a folder"),
        ("text/set", "is a file, not a folder"),
    ],
)
def test_dataset_checks_its_folder_before_any_rollout(
    where: str,
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    first, _, rest = where.partition("/")
    out = files[first] / rest if rest else files[first]
    argv = ["dataset", "--out", str(out), "--count", "1", "--duration", "0.1"]
    line = _refused(argv, expected, tmp_path, capsys)
    assert f"--out {out}" in line


@pytest.mark.parametrize("force", [False, True])
def test_dataset_checks_its_manifest_before_any_rollout(
    force: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: the rollouts ran, then the manifest was overwritten without --force, or the
    # command blocked for ever writing into the pipe.
    out = tmp_path / "set"
    out.mkdir()
    manifest = out / "training_set.json"
    if force:
        os.mkfifo(manifest)
    else:
        manifest.write_text("{}", encoding="utf-8")
    argv = ["dataset", "--out", str(out), "--count", "1", "--duration", "0.1"]
    expected = "is a named pipe, not a file; it is never replaced" if force else "--force"
    _refused([*argv, *(["--force"] if force else [])], expected, tmp_path, capsys)


# ----------------------------------------------------------------------------- classify


@pytest.mark.parametrize(
    ("option", "expected"),
    [
        (["--elm-hidden", "0"], "argument --elm-hidden: 0 is out of range; valid: 1 to 5000 nodes"),
        (["--elm-hidden", "40,99999999"], "argument --elm-hidden: 99999999 is out of range"),
        (["--elm-hidden", "1.5"], "argument --elm-hidden: '1.5' is not an integer"),
        (["--elm-c", "nan"], "argument --elm-c: nan is out of range; valid: greater than 0"),
        (["--elm-c", "1e3,-1"], "argument --elm-c: -1 is out of range"),
        (["--elm-activation", "softplus"], "argument --elm-activation: 'softplus' is unknown"),
        (["--classifiers", "knn"], "argument --classifiers: 'knn' is unknown; valid: elm, svm"),
        (["--classifiers", "elm,elm"], "argument --classifiers: 'elm,elm' lists a value twice"),
        (["--classifiers", ","], "argument --classifiers: ',' lists no value"),
        (["--folds", "1"], "argument --folds: 1 is out of range; valid: >= 2 folds"),
        (["--folds", "3"], "--folds 3 is out of range; valid: 2 to 2 folds"),
        (["--inner-folds", "0"], "argument --inner-folds: 0 is out of range; valid: >= 2 folds"),
        (["--seed", "-1"], "argument --seed: -1 is out of range; valid: >= 0"),
    ],
)
def test_classify_names_a_bad_option_before_reading_a_log(
    option: list[str],
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # The logs are not logs: a check that came only after reading them would name them.
    other = tmp_path / "other.mcap"
    other.write_bytes(b"nor is this")
    argv = ["classify", str(files["text"]), str(other), "--out", str(tmp_path / "c"), *option]
    _refused(argv, expected, tmp_path, capsys)


@pytest.mark.parametrize(
    ("logs", "expected"),
    [
        (["text", "pipe"], "LOGS {pipe} is a named pipe, not a file"),
        (["text", "text"], "LOGS names {text} twice; give each log once"),
        (["text", "alias"], "LOGS names {alias} twice (as {text} and {alias})"),
        (["tmp", "text"], "LOGS names {text} twice; give each log once"),  # in the folder
    ],
)
def test_classify_checks_each_log_once(
    logs: list[str],
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Before: a log given twice was two rollouts (tested on its own data), a pipe was read.
    paths = {**files, "tmp": tmp_path, "alias": files["folder"] / ".." / files["text"].name}
    argv = ["classify", *(str(paths[k]) for k in logs), "--out", str(tmp_path / "c")]
    _refused(argv, expected.format(**{k: str(v) for k, v in paths.items()}), tmp_path, capsys)


@pytest.mark.parametrize(
    ("where", "expected"),
    [
        ("text", "exists and is a file, not a folder"),
        ("pipe", "exists and is a named pipe, not a folder"),
        ("text/c", "is a file, not a folder"),
        ("earlier", "classify_report.json already exists (overwrite it with --force)"),
        ("pipe-figure", "fig2_accuracy.png exists and is a named pipe, not a file"),
    ],
)
def test_classify_checks_its_folder_before_reading_a_log(
    where: str,
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = {"text": files["text"], "pipe": files["pipe"], "text/c": files["text"] / "c"}.get(
        where, files["folder"]
    )
    if where == "earlier":
        (out / "classify_report.json").write_text("{}", encoding="utf-8")
    if where == "pipe-figure":
        os.mkfifo(out / "fig2_accuracy.png")
    other = tmp_path / "other.mcap"
    other.write_bytes(b"nor is this")
    force = ["--force"] if where == "pipe-figure" else []
    argv = ["classify", str(files["text"]), str(other), "--out", str(out), *force]
    line = _refused(argv, expected, tmp_path, capsys)
    assert f"--out {out}" in line


# ----------------------------------------------------------------------------- plot, report


@pytest.mark.parametrize("command", ["plot", "report"])
@pytest.mark.parametrize(
    ("option", "expected"),
    [
        (["--dpi", "5"], "argument --dpi: dpi = 5 is out of range; valid: an integer 150 to 1200"),
        (["--dpi", "nan"], "argument --dpi: 'nan' is not an integer [dots per inch]"),
        (["--dpi", "99999"], "valid: an integer 150 to 1200 [dots per inch]"),
    ],
)
def test_plot_and_report_name_a_bad_resolution(
    command: str,
    option: list[str],
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = [command, str(files["text"]), "--out", str(tmp_path / "figs"), *option]
    _refused(argv, expected, tmp_path, capsys)


@pytest.mark.parametrize("command", ["plot", "report"])
@pytest.mark.parametrize(
    ("log", "expected"),
    [
        ("missing", "LOG {path}: no such file"),
        ("folder", "LOG {path} is a directory, not a file"),
        ("pipe", "LOG {path} is a named pipe, not a file"),
    ],
)
def test_plot_and_report_check_each_log_file_first(
    command: str,
    log: str,
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Before: report drew the other logs and wrote a page naming the missing one.
    path = files.get(log, tmp_path / "missing.mcap")
    logs = [str(files["text"]), str(path)] if command == "report" else [str(path)]
    argv = [command, *logs, "--out", str(tmp_path / "figs")]
    _refused(argv, expected.format(path=path), tmp_path, capsys)


def _earlier_figure(command: str, out: Path) -> Path:
    """The file an earlier run left in ``out`` (for report: in the log's own folder)."""
    return out / "ca_timeline.png" if command == "plot" else out / "notes" / "ca_timeline.png"


@pytest.mark.parametrize("command", ["plot", "report"])
@pytest.mark.parametrize(
    ("where", "expected"),
    [
        ("text", "exists and is a file, not a folder"),
        ("pipe", "exists and is a named pipe, not a folder"),
        ("text/figs", "is a file, not a folder"),
        ("earlier", "ca_timeline.png already exists (overwrite it with --force)"),
        ("pipe-figure", "ca_timeline.png exists and is a named pipe, not a file"),
    ],
)
def test_plot_and_report_check_their_folder_before_reading_a_log(
    command: str,
    where: str,
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Before: the log was read (here: refused as not MCAP) and the figures drawn first,
    # then writing failed or blocked on the pipe; an earlier figure was overwritten.
    targets = {"text": files["text"], "pipe": files["pipe"], "text/figs": files["text"] / "figs"}
    out = targets.get(where, files["folder"])
    figure = _earlier_figure(command, out)
    if where in ("earlier", "pipe-figure"):
        figure.parent.mkdir(exist_ok=True)
    if where == "earlier":
        figure.write_bytes(b"an earlier figure")
    if where == "pipe-figure":
        os.mkfifo(figure)
    force = ["--force"] if where == "pipe-figure" else []
    argv = [command, str(files["text"]), "--out", str(out), *force]
    line = _refused(argv, expected, tmp_path, capsys)
    assert f"--out {out}" in line


def test_report_names_its_own_page_already_there(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (files["folder"] / "report.md").write_text("# an earlier report\n", encoding="utf-8")
    argv = ["report", str(files["text"]), "--out", str(files["folder"])]
    _refused(argv, "report.md already exists (overwrite it with --force)", tmp_path, capsys)


@pytest.mark.parametrize("title", ["", "  ", "two\nlines"])
def test_report_needs_a_one_line_title(
    title: str, files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["report", str(files["text"]), "--out", str(tmp_path / "r"), "--title", title]
    _refused(argv, "argument --title:", tmp_path, capsys)


def test_report_writes_nothing_when_no_log_can_be_read(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: exit 2, but report.md and report.html were written (and --out created).
    other = tmp_path / "other.mcap"
    other.write_bytes(b"\x89MCAP0\r\n but nothing more")
    out = tmp_path / "report"
    argv = ["report", str(files["text"]), str(other), "--out", str(out)]
    line = _refused(
        argv, "none of the 2 log(s) could be read, so nothing was written", tmp_path, capsys
    )
    assert line.startswith("ca-biped report: error:")
    assert f"{files['text']}: not an MCAP file" in line and str(other) in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("name", "folder"),
    [
        ("walk.mcap", "walk"),
        ("walk.mcap.active", "walk"),
        ("...mcap", "log"),  # was "..": the figures went into the parent of --out
        ("..mcap", "log"),
        (".mcap", "log"),
        (".hidden.mcap", "hidden"),
        ("report.md.mcap", "report.md_log"),  # was the page's own name: Errno 21
        ("report.html.mcap", "report.html_log"),
        ("report.mcap", "report_log"),
        ("REPORT.MD.mcap", "REPORT.MD_log"),
        ("a b#1?%.mcap", "a_b_1__"),
        ("run\\x.mcap", "run_x"),
        ("notes.txt", "notes"),
    ],
)
def test_figure_folders_stay_inside_out_and_off_the_page_names(name: str, folder: str) -> None:
    (got,) = figure_dir_names([Path("logs") / name])
    assert got == folder
    assert Path(got).name == got and got not in (".", "..") and not got.startswith(".")
    assert got.casefold() not in {f.casefold() for f in REPORT_FILES}


def test_figure_folders_of_logs_of_one_name_differ() -> None:
    paths = [Path("a/run.mcap"), Path("b/run.mcap"), Path("c/RUN.mcap"), Path("d/run_2.mcap")]
    assert figure_dir_names(paths) == ("run", "run_2", "RUN_3", "run_2_2")


# ----------------------------------------------------------------------------- stability


@pytest.mark.parametrize(
    ("setup", "expected"),
    [
        ("results", "stability.json already exists (overwrite it with --force)"),
        ("pipe-results", "stability.json exists and is a named pipe, not a file"),
        ("folder-figure", "convergence.png exists and is a directory, not a file"),
        ("under-a-file", "is a file, not a folder"),
    ],
)
def test_stability_checks_its_folder_before_the_first_stride(
    setup: str,
    expected: str,
    files: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Before: the whole analysis ran (minutes), then writing failed, blocked on the pipe
    # or overwrote the earlier results.
    out = files["text"] / "stab" if setup == "under-a-file" else files["folder"]
    force: list[str] = ["--force"]
    if setup == "results":
        (out / "stability.json").write_text("{}", encoding="utf-8")
        force = []
    elif setup == "pipe-results":
        os.mkfifo(out / "stability.json")
    elif setup == "folder-figure":
        (out / "convergence.png").mkdir()
    argv = ["stability", "--out", str(out), "--quick", *force]
    line = _refused(argv, expected, tmp_path, capsys)
    assert f"--out {out}" in line


def test_stability_names_a_config_that_is_not_a_file(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: "controller config file not found: <folder>".
    for kind, words in (("folder", "a directory"), ("pipe", "a named pipe")):
        argv = ["stability", "--out", str(tmp_path / "s"), "--config", str(files[kind])]
        _refused(argv, f"--config {files[kind]} is {words}, not a file", tmp_path, capsys)


# ----------------------------------------------------------------------------- read-only


def _read_only(monkeypatch: pytest.MonkeyPatch, folder: Path) -> None:
    """Make ``folder`` look read-only to ``os.access`` (root may write anywhere)."""
    real: Callable[..., bool] = os.access

    def access(path: object, mode: int, *args: object, **kwargs: object) -> bool:
        if Path(str(path)) == folder and mode & os.W_OK:
            return False
        return real(path, mode, *args, **kwargs)

    monkeypatch.setattr(os, "access", access)


@pytest.mark.parametrize("command", ["dataset", "classify", "plot", "report", "stability"])
@pytest.mark.parametrize("new", [False, True])
def test_a_read_only_folder_is_named_before_any_work(
    command: str,
    new: bool,
    files: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    locked = files["folder"]
    out = locked / "new" / "deeper" if new else locked
    other = tmp_path / "other.mcap"
    other.write_bytes(b"nor is this")
    argv = {
        "dataset": ["dataset", "--count", "1", "--duration", "0.1"],
        "classify": ["classify", str(files["text"]), str(other)],
        "plot": ["plot", str(files["text"])],
        "report": ["report", str(files["text"])],
        "stability": ["stability", "--quick"],
    }[command]
    _read_only(monkeypatch, locked)
    _refused([*argv, "--out", str(out)], f"the folder {locked} is not writable", tmp_path, capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into read-only directories")
@pytest.mark.parametrize("command", ["plot", "report"])
def test_a_really_read_only_folder_is_named(
    command: str, files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    locked = files["folder"]
    locked.chmod(0o500)
    try:
        argv = [command, str(files["text"]), "--out", str(locked)]
        _refused(argv, f"the folder {locked} is not writable", tmp_path, capsys)
    finally:
        locked.chmod(0o700)


# ----------------------------------------------------------------------------- real logs


@pytest.fixture(scope="module")
def tiny_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 0.4 s rollout: enough for the stick diagram and the CA timeline."""
    from ca_biped.run.rollout import RolloutOptions, run_rollout

    path = tmp_path_factory.mktemp("tiny") / "walk.mcap"
    run_rollout(RolloutOptions(duration_s=0.4, log_path=path))
    return path


@pytest.mark.parametrize(
    ("name", "folder"), [("...mcap", "log"), ("report.md.mcap", "report.md_log")]
)
def test_report_figures_of_an_oddly_named_log_stay_inside_out(
    name: str, folder: str, tiny_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: "...mcap" put its figures into the parent of --out; "report.md.mcap" made
    # the folder report.md and writing the page failed with Errno 21.
    log = tmp_path / "logs" / name
    log.parent.mkdir()
    log.write_bytes(tiny_log.read_bytes())
    out = tmp_path / "parent" / "report"
    argv = ["report", str(log), "--out", str(out), "--dpi", DPI, "--format", "svg"]
    assert main(argv) == 0, capsys.readouterr().err
    capsys.readouterr()
    assert sorted(p.name for p in (tmp_path / "parent").iterdir()) == ["report"]
    assert (out / "report.md").is_file() and (out / "report.html").is_file()
    drawn = sorted(p.name for p in (out / folder).iterdir())
    assert "ca_timeline.svg" in drawn and "stick_diagram.svg" in drawn
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f"]({folder}/ca_timeline.svg)" in md
    # Again: refused without --force, every figure and the page replaced with it.
    assert main(argv) == 2
    assert "already exist" in _error_line(capsys)
    assert main([*argv, "--force"]) == 0


@pytest.mark.unit
@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--json", "/nonexistent/b.json"], "the folder /nonexistent does not exist"),
        (["--workers", "0"], "--workers"),
    ],
)
def test_bench_checks_its_options_before_measuring(
    extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # Before: --json was written after minutes of measuring (or failed then), and
    # --workers 0 named no option.
    assert main(["bench", "--quick", *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "[bench]" not in err, err


@pytest.mark.unit
def test_bench_refuses_an_existing_json_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "b.json"
    out.write_text("{}")
    assert main(["bench", "--quick", "--json", str(out)]) == 2
    assert "exists (overwrite it with --force)" in capsys.readouterr().err
    assert out.read_text() == "{}"
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    assert main(["bench", "--quick", "--json", str(fifo), "--force"]) == 2
    assert "not a file" in capsys.readouterr().err
