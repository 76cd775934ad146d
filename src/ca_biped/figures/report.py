"""The report page of several rollout logs: ``report.md`` and ``report.html``.

:func:`build_report` draws the figures of each log (:func:`ca_biped.figures.plots.plot_log`,
one sub-directory each) and writes one Markdown page, ``report.md``, and the same content
as a self-contained ``report.html``, showing the figures with the run metadata, the gait
measures and the error-analysis table. Figures that cannot be drawn are listed with the
reason; a log that cannot be read is reported as such, and the others still are. When no
log can be read, nothing is written.

A log's sub-directory is named after its file (:func:`figure_dir_names`), made safe: it
always lies inside the output folder and never takes the name of the page's own files.

The command is :mod:`ca_biped.cli.report`.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Final, NamedTuple

from ca_biped.exceptions import LogFormatError
from ca_biped.figures.formats import DEFAULT_DPI, check_dpi, check_formats
from ca_biped.figures.plots import PlotResult, plot_log

__all__ = [
    "REPORT_FILES",
    "LogReport",
    "ReportFiles",
    "build_report",
    "figure_dir_names",
    "render_html",
    "render_markdown",
]

#: The page's own files, written into the output folder next to the logs' sub-directories.
REPORT_FILES: Final = ("report.md", "report.html")
_WEB_FORMATS: Final = ("png", "svg")  # formats a browser shows inline
_LOG_SUFFIXES: Final = (".mcap.active", ".mcap")
# Characters kept in a sub-directory name besides letters and digits: nothing that is a
# path separator, or that Markdown links and URLs would read specially (space, #, %, ?).
_NAME_CHARS: Final = frozenset("-_+.")
# Names no log's folder may take, casefolded (on a case-insensitive file system Report.md
# is report.md): the page's files and their stems.
_RESERVED: Final = frozenset(n.casefold() for f in REPORT_FILES for n in (f, Path(f).stem))

_CAPTIONS: Final = {
    "phase_portrait": (
        "Hip and knee phase portraits (cf. paper Fig. 6): every stride, coloured by CA "
        "sub-phase; the first strides grey; the mean limit cycle in black."
    ),
    "stick_diagram": (
        "Stick diagram (cf. paper Fig. 3) from the logged qpos by MuJoCo forward "
        "kinematics; bands: each leg's CA sub-phase along the walk."
    ),
    "human_comparison": (
        "Joint angles over the normalised gait cycle (cf. paper Fig. 5): simulation "
        "mean ± 1 SD over strides against the human mean ± 1 SD."
    ),
    "ground_reaction": (
        "Vertical ground-reaction force per foot over stance (0 % heel strike, 100 % toe-off), "
        "in body weights: simulation mean ± 1 SD over strides, first and second peak and the "
        "trough between them marked. Grey boxes: the target ranges of issue 15 summarising "
        "typical adult level walking (peaks 1.0-1.3 BW at about 20-30 % and 70-80 % of "
        "stance, trough 0.6-0.9 BW at about 50 %; the double hump of Perry & Burnfield 2010, "
        "Gait Analysis, ch. on ground reaction forces, and Winter 2009, Biomechanics and "
        "Motor Control of Human Movement), not a normative data set."
    ),
    "error_analysis": "Error analysis (cf. paper Section 4): RMSE, MAE, Pearson r, Spearman rho.",
    "ca_timeline": (
        "CA states over time (cf. paper Figs. 1 and 4): transition causes as markers, "
        "prediction mismatches in red."
    ),
}
_TITLES: Final = {
    "phase_portrait": "Phase portraits",
    "stick_diagram": "Stick diagram",
    "human_comparison": "Comparison with human data",
    "ground_reaction": "Vertical ground-reaction force",
    "error_analysis": "Error analysis (chart)",
    "ca_timeline": "CA timeline",
}


# ----------------------------------------------------------------------------- report


class LogReport(NamedTuple):
    """One log's part of the report."""

    log_path: Path
    out_dir: Path  # the log's figure directory
    result: PlotResult | None  # None when the file could not be read
    error: str  # why it could not be read (or gave no figure), else ""


class ReportFiles(NamedTuple):
    """Files written by :func:`build_report`."""

    markdown: Path
    html: Path
    logs: tuple[LogReport, ...]

    @property
    def ok(self) -> bool:
        """True when every log gave at least one figure."""
        return all(r.result is not None and r.result.n_drawn > 0 for r in self.logs)


def _log_stem(path: Path) -> str:
    """A folder name for a log's figures: its file name without the log suffix, every
    character that is not a letter, a digit or one of ``-_+.`` replaced by ``_``, and no
    leading dot (so never ``.``, ``..`` or a hidden folder); ``log`` when nothing is left,
    and ``<name>_log`` when the name is one of :data:`REPORT_FILES` or their stems."""
    name = path.name
    for suffix in _LOG_SUFFIXES:
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    else:
        name = path.stem
    safe = "".join(c if c.isalnum() or c in _NAME_CHARS else "_" for c in name).lstrip(".")
    if not safe:
        return "log"
    return f"{safe}_log" if safe.casefold() in _RESERVED else safe


def figure_dir_names(log_paths: Sequence[str | Path]) -> tuple[str, ...]:
    """The sub-directory of each log's figures, in order: :func:`_log_stem`, made unique
    (``name_2``, ``name_3``, ... for logs of one name from different folders)."""
    used: set[str] = set()
    names = []
    for raw in log_paths:
        stem = _log_stem(Path(raw))
        name, k = stem, 2
        while name.casefold() in used:
            name, k = f"{stem}_{k}", k + 1
        used.add(name.casefold())
        names.append(name)
    return tuple(names)


def build_report(
    log_paths: Sequence[str | Path],
    out_dir: str | Path,
    formats: Sequence[str] = ("png",),
    dpi: int = DEFAULT_DPI,
    title: str = "ca-biped rollout report",
    report: Callable[[str], None] | None = None,
) -> ReportFiles:
    """Draw the figures of each log into ``out_dir/<log name>/`` and write the report.

    Args:
        log_paths: Rollout logs, at least one.
        out_dir: Output directory (created if needed); gets :data:`REPORT_FILES` and one
            sub-directory per log (:func:`figure_dir_names`).
        formats: Figure formats (see :data:`ca_biped.figures.formats.FORMATS`).
        dpi: Raster resolution [dots per inch].
        title: Title of the page.
        report: Called with a one-line message per skipped figure or unreadable log.

    Raises:
        ValueError: No logs, or bad formats or dpi.
        LogFormatError: No log could be read (nothing was written; the message gives
            each log's reason).
    """
    if not log_paths:
        raise ValueError("build_report needs at least one log file")
    check_formats(formats)
    check_dpi(dpi)
    out = Path(out_dir)
    say = report or (lambda _m: None)
    parts = []
    for raw, name in zip(log_paths, figure_dir_names(log_paths), strict=True):
        path = Path(raw)
        sub = out / name
        try:
            result = plot_log(path, sub, formats, dpi, report=say)  # creates sub once read
        except LogFormatError as exc:
            say(f"{path}: unreadable: {exc}")
            parts.append(LogReport(path, sub, None, str(exc)))
            continue
        error = "" if result.n_drawn else f"no figure could be drawn: {result.describe_skipped()}"
        if error:
            say(f"{path}: {error}")
        parts.append(LogReport(path, sub, result, error))
    if all(r.result is None for r in parts):
        raise LogFormatError(
            f"none of the {len(parts)} log(s) could be read, so nothing was written: "
            + "; ".join(r.error for r in parts)
        )
    out.mkdir(parents=True, exist_ok=True)
    md_path, html_path = (out / name for name in REPORT_FILES)
    md_path.write_text(render_markdown(parts, out, title), encoding="utf-8")
    html_path.write_text(render_html(parts, out, title), encoding="utf-8")
    return ReportFiles(md_path, html_path, tuple(parts))


# ----------------------------------------------------------------------------- content
# The page is built once as a list of blocks and rendered to Markdown and to HTML, so the
# two always say the same thing.


class _Block(NamedTuple):
    kind: str  # "h1", "h2", "h3", "p", "table", "image", "list", "link"
    data: Any


def _fmt(value: Any, digits: int = 3) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.{digits}f}" if math.isfinite(value) else str(value)
    return str(value)


def _run_rows(r: LogReport) -> list[tuple[str, str]]:
    assert r.result is not None
    log = r.result.log
    run, res = log.run, log.result or {}
    push = run.get("push")
    push_text = (
        f"{push.get('force_n'):g} N at {push.get('start_s'):g} s for {push.get('duration_s'):g} s"
        if isinstance(push, dict)
        else "none"
    )
    controller = run.get("controller")
    controller_name = controller.get("controller") if isinstance(controller, dict) else None
    versions = run.get("versions") or {}
    rows = [
        ("file", str(log.path)),
        ("finished", _fmt(log.finished)),
        ("termination", str(log.termination)),
        ("reason", _fmt(res.get("reason"))),
        ("simulated time [s]", _fmt(res.get("duration_s"))),
        ("strides (rollout count)", _fmt(res.get("strides"))),
        ("distance [m]", _fmt(res.get("distance_m"))),
        ("mean speed [m/s]", _fmt(res.get("mean_speed_mps"))),
        ("cadence [steps/min]", _fmt(res.get("cadence_steps_per_min"), 1)),
        ("seed", _fmt(run.get("seed"))),
        ("slope [deg]", _fmt(run.get("slope_deg"))),
        ("speed class", _fmt(run.get("speed_class"))),
        ("push", push_text),
        ("controller", _fmt(controller_name)),
        ("log rate [Hz]", _fmt(run.get("log_rate_hz"), 1)),
        ("state samples", str(log.n_samples)),
        ("git revision", _fmt(run.get("git_revision"))),
        ("ca-biped / MuJoCo", f"{versions.get('ca_biped', '-')} / {versions.get('mujoco', '-')}"),
    ]
    return rows


def _metrics_rows(r: LogReport) -> list[tuple[str, str]]:
    assert r.result is not None and r.result.metrics is not None
    m = r.result.metrics
    return [
        ("strides measured (left)", str(m.strides)),
        ("strides pooled in the mean cycle (both legs)", str(m.n_cycles)),
        ("speed [m/s]", _fmt(m.speed_mps)),
        ("cadence [steps/min]", _fmt(m.cadence_steps_per_min, 1)),
        ("stance share", _fmt(m.stance_share)),
        ("double-support share", _fmt(m.double_support_share)),
    ]


def _error_table(r: LogReport) -> tuple[list[str], list[list[str]]]:
    assert r.result is not None and r.result.error_analysis is not None
    ea = r.result.error_analysis
    head = ["joint", "RMSE [deg]", "MAE [deg]", "Pearson r", "Spearman rho"]
    body = [
        [j, f"{c.rmse_deg:.2f}", f"{c.mae_deg:.2f}", f"{c.pearson_r:.3f}", f"{c.spearman_rho:.3f}"]
        for j, c in ea.joints.items()
    ]
    return head, body


def _rel(path: Path, root: Path) -> str:
    return Path(os.path.relpath(path, root)).as_posix()


def _blocks(parts: Sequence[LogReport], root: Path, title: str) -> list[_Block]:
    """The whole page: title, summary table, then one section per log."""
    from ca_biped import __version__

    blocks = [
        _Block("h1", title),
        _Block(
            "p",
            f"{len(parts)} rollout log(s), figures by ca-biped {__version__}. Gait cycles run "
            "from a heel strike (force-based) to the next heel strike of the same leg; the "
            "first strides of each leg are left out of the means.",
        ),
        _Block("h2", "Summary"),
        _Block(
            "table",
            (
                ["log", "termination", "time [s]", "speed [m/s]", "figures", "skipped"],
                [_summary_row(r) for r in parts],
            ),
        ),
    ]
    for i, r in enumerate(parts, start=1):
        blocks.append(_Block("h2", f"{i}. {r.log_path.name}"))
        blocks += _log_blocks(r, root)
    return blocks


def _summary_row(r: LogReport) -> list[str]:
    if r.result is None:
        return [r.log_path.name, "unreadable", "-", "-", "0", "-"]
    log = r.result.log
    res = log.result or {}
    return [
        log.path.name,
        log.termination,
        _fmt(res.get("duration_s"), 2),
        _fmt(res.get("mean_speed_mps")),
        str(r.result.n_drawn),
        ", ".join(r.result.skipped) or "none",
    ]


def _log_blocks(r: LogReport, root: Path) -> list[_Block]:
    """One log's section: notes, run, gait measures, error analysis, figures."""
    if r.result is None:
        return [_Block("p", f"The file could not be read: {r.error}")]
    result = r.result
    blocks = [_Block("p", f"Note: {note}") for note in result.notes]
    blocks.append(_Block("h3", "Run"))
    blocks.append(_Block("table", (["item", "value"], [list(x) for x in _run_rows(r)])))
    if result.metrics is not None:
        blocks.append(_Block("h3", "Gait measures (from the contact forces)"))
        rows = [list(x) for x in _metrics_rows(r)]
        blocks.append(_Block("table", (["measure", "value"], rows)))
    if result.error_analysis is not None:
        ea = result.error_analysis
        blocks.append(_Block("h3", "Error analysis"))
        blocks.append(
            _Block(
                "p",
                f"Simulated mean cycle ({ea.n_cycles} strides) against the human mean of "
                f"the {ea.speed_class} class (Schwartz, Rozumalski & Trost 2008).",
            )
        )
        blocks.append(_Block("table", _error_table(r)))
        blocks.append(
            _Block("links", [(t.name, _rel(t, root)) for t in result.tables]),
        )
    if result.skipped:
        blocks.append(_Block("h3", "Figures not drawn"))
        blocks.append(_Block("list", [f"{k}: {v}" for k, v in result.skipped.items()]))
    for name, files in result.figures.items():
        blocks += _figure_blocks(name, files, root)
    return blocks


def _figure_blocks(name: str, files: tuple[Path, ...], root: Path) -> list[_Block]:
    """A figure's heading, its inline image (the first web format), caption, other files."""
    blocks = [_Block("h3", _TITLES.get(name, name))]
    shown = next((f for f in files if f.suffix.lstrip(".") in _WEB_FORMATS), None)
    if shown is not None:
        blocks.append(_Block("image", (_TITLES.get(name, name), _rel(shown, root))))
    blocks.append(_Block("p", _CAPTIONS.get(name, "")))
    others = [f for f in files if f is not shown]
    if others:
        blocks.append(_Block("links", [(f.name, _rel(f, root)) for f in others]))
    return blocks


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(parts: Sequence[LogReport], root: Path, title: str) -> str:
    """The report as Markdown (image paths relative to ``root``)."""
    out: list[str] = []
    for b in _blocks(parts, root, title):
        if b.kind in ("h1", "h2", "h3"):
            out += ["#" * int(b.kind[1]) + " " + b.data, ""]
        elif b.kind == "p":
            out += [b.data, ""]
        elif b.kind == "table":
            head, rows = b.data
            out.append("| " + " | ".join(_md_cell(h) for h in head) + " |")
            out.append("|" + "|".join("---" for _ in head) + "|")
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out.append("")
        elif b.kind == "image":
            alt, src = b.data
            out += [f"![{alt}]({src})", ""]
        elif b.kind == "list":
            out += [f"- {item}" for item in b.data] + [""]
        elif b.kind == "links":
            out += ["Files: " + ", ".join(f"[{n}]({src})" for n, src in b.data), ""]
    return "\n".join(out).rstrip() + "\n"


_CSS: Final = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 64rem;
       margin: 2rem auto; padding: 0 1rem; color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.5rem 0 1rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: left; }
th { background: #f2f2f2; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
h2 { border-bottom: 1px solid #ddd; padding-bottom: 0.2rem; margin-top: 2.5rem; }
"""


def render_html(parts: Sequence[LogReport], root: Path, title: str) -> str:
    """The report as a standalone HTML page (same content as :func:`render_markdown`)."""
    e = html.escape
    out = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        f"<title>{e(title)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
    ]
    for b in _blocks(parts, root, title):
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{e(b.data)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{e(b.data)}</p>")
        elif b.kind == "table":
            head, rows = b.data
            out.append("<table>")
            out.append("<tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>")
            out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in row) + "</tr>" for row in rows]
            out.append("</table>")
        elif b.kind == "image":
            alt, src = b.data
            out.append(f'<p><img src="{e(src)}" alt="{e(alt)}"></p>')
        elif b.kind == "list":
            out.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b.data) + "</ul>")
        elif b.kind == "links":
            links = ", ".join(f'<a href="{e(src)}">{e(n)}</a>' for n, src in b.data)
            out.append(f"<p>Files: {links}</p>")
    out += ["</body>", "</html>"]
    return "\n".join(out) + "\n"
