"""The report as one self-contained HTML file: inline CSS, figures embedded as base64 PNG.

It opens offline in any browser and needs no JavaScript. Sections: summary
(metrics table, best value per column in bold), figures, notes, inputs.
:func:`write_report` is what ``hydronav compare`` and ``hydronav reconstruct``
call; :func:`render_report` gives the text.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping
from dataclasses import dataclass
from html import escape
from pathlib import Path
from typing import Any

from smoother.config.model import Config
from smoother.errors import OutputError
from smoother.estimate import Estimate
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.reference import Reference, SurveyedPath, TimedReference
from smoother.evaluation.verdict import Verdict
from smoother.mapping.seabed_map import SeabedMap
from smoother.output import write_text_atomic
from smoother.report import seabed as seabed_figures
from smoother.report.content import ReportContent, ReportInputs, build_content
from smoother.report.figures import Figure
from smoother.report.tables import metric_rows
from smoother.report.terrain_loops import loops_section
from smoother.streams import SensorData

REPORT_HTML = "report.html"


@dataclass(frozen=True)
class _Column:
    key: str
    label: str
    digits: int
    lower_is_better: bool = True


_TRAJECTORY_COLUMNS = (
    _Column("rms_horizontal_m", "horizontal RMS [m]", 3),
    _Column("rms_3d_m", "3-D RMS [m]", 3),
    _Column("max_horizontal_m", "max horizontal [m]", 3),
    _Column("final_horizontal_m", "final horizontal [m]", 3),
    _Column("rms_horizontal_pct_distance", "horizontal RMS [% of distance]", 2),
    _Column("final_horizontal_pct_distance", "final [% of distance]", 2),
    _Column("rpe_10m_rms_m", "drift per 10 m, RMS [m]", 3),
    _Column("heading_rms_deg", "heading RMS [deg]", 2),
    _Column("velocity_rms_m_s", "velocity RMS [m/s]", 3),
    _Column("current_rms_m_s", "current RMS [m/s]", 3),
    _Column("position_nees_mean", "position NEES (expect 3)", 2, lower_is_better=False),
    _Column("final_sigma_horizontal_m", "final 1-sigma horizontal [m]", 3, False),
)
_PATH_COLUMNS = (
    _Column("mean_distance_m", "mean distance to path [m]", 3),
    _Column("rms_distance_m", "RMS distance to path [m]", 3),
    _Column("max_distance_m", "max distance to path [m]", 3),
    _Column("distance_m", "distance travelled [m]", 1, lower_is_better=False),
    _Column("final_sigma_horizontal_m", "final 1-sigma horizontal [m]", 3, False),
)
_SUMMARY_COLUMNS = (
    _Column("duration_s", "duration [s]", 1, lower_is_better=False),
    _Column("final_sigma_horizontal_m", "final 1-sigma horizontal [m]", 3, False),
)
_RUN_TIME = _Column("run_time_s", "run time [s]", 1)


def write_report(
    out_dir: Path,
    estimates: Mapping[str, Estimate],
    *,
    reference: Reference | None,
    data: SensorData,
    config: Config,
    inputs: ReportInputs,
    alignment: Alignment = Alignment.NONE,
    failures: Mapping[str, str] | None = None,
    run_times_s: Mapping[str, float] | None = None,
    verdicts: Mapping[str, Verdict] | None = None,
    seabed: Mapping[str, SeabedMap] | None = None,
    terrain_loops: Mapping[str, Mapping[str, Any]] | None = None,
    name: str = REPORT_HTML,
) -> Path:
    """Evaluate, draw and write ``out_dir/<name>`` (atomically); returns its path."""
    content = build_content(
        estimates,
        reference=reference,
        data=data,
        config=config,
        inputs=inputs,
        alignment=alignment,
        failures=failures,
        run_times_s=run_times_s,
        verdicts=verdicts,
        seabed=seabed,
        terrain_loops=terrain_loops,
    )
    return write_report_html(out_dir, content, name=name)


def write_report_html(out_dir: Path, content: ReportContent, *, name: str = REPORT_HTML) -> Path:
    """Write an already built report into ``out_dir/<name>``."""
    path = Path(out_dir) / name
    try:
        write_text_atomic(path, render_report(content))
    except OSError as err:
        raise OutputError(f"cannot write the report {path}: {err.strerror}") from err
    return path


def render_report(content: ReportContent) -> str:
    """The whole HTML document."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        "<head>",
        '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(content.title)}</title>",
        f"<style>{_CSS}</style>",
        "</head>",
        "<body>",
        "<main>",
        f"<h1>{escape(content.title)}</h1>",
        _lede(content),
        _verdicts(content),
        _contents(content),
        '<section id="metrics">',
        "<h2>Metrics</h2>",
        _metrics_table(content),
        "</section>",
    ]
    numbered = list(enumerate(_ordered_figures(content), start=1))
    parts.extend(_figure_html(i, f) for i, f in numbered if not seabed_figures.is_seabed(f))
    parts.append(_seabed(content, [(i, f) for i, f in numbered if seabed_figures.is_seabed(f)]))
    if content.terrain_loops:
        parts.append(loops_section(content.terrain_loops))
    if content.notes:
        parts.append('<section id="notes"><h2>Notes</h2><ul>')
        parts.extend(f"<li>{escape(note)}</li>" for note in content.notes)
        parts.append("</ul></section>")
    parts.append(_repairs(content))
    parts.extend([_inputs_table(content), "</main>", "</body>", "</html>"])
    return "\n".join(parts) + "\n"


def _lede(content: ReportContent) -> str:
    reference = content.reference
    if isinstance(reference, TimedReference):
        against = f"against the timed reference {reference.description}"
    elif isinstance(reference, SurveyedPath):
        against = f"against the surveyed path {reference.description}"
    else:
        against = "without a reference"
    n_ok, n_failed = len(content.estimates), len(content.failures)
    failed = f", {n_failed} failed" if n_failed else ""
    return (
        f'<p class="lede">{n_ok} estimator{"s" if n_ok != 1 else ""} {escape(against)}'
        f"{failed}. Alignment: {escape(content.alignment.label)}.</p>"
    )


def _verdicts(content: ReportContent) -> str:
    """The verdict on each estimate against its own inputs, with every reason not ``ok``."""
    if not content.verdicts:
        return ""
    items = []
    for name, verdict in content.verdicts.items():
        status = verdict.status.value
        reasons = "".join(f"<li>{escape(r.line())}</li>" for r in verdict.reasons)
        items.append(
            f'<li><strong>{escape(name)}</strong>: <span class="verdict-{status}">{status}</span>'
            + (f"<ul>{reasons}</ul>" if reasons else "")
            + "</li>"
        )
    return (
        '<section id="verdict"><h2>Verdict</h2>'
        "<p>Each estimate against its own inputs (no reference needed).</p>"
        f'<ul class="verdicts">{"".join(items)}</ul></section>'
    )


def _ordered_figures(content: ReportContent) -> list[Figure]:
    """The figures in the order of the page: the seabed section's come last, inside it."""
    figures = list(content.figures)
    return [f for f in figures if not seabed_figures.is_seabed(f)] + [
        f for f in figures if seabed_figures.is_seabed(f)
    ]


def _seabed(content: ReportContent, numbered: list[tuple[int, Figure]]) -> str:
    """The crossover check per estimator, each map's crossings and the section's figures
    (``numbered``: their numbers on the page)."""
    if not content.seabed:
        return ""
    parts = [
        '<section id="seabed"><h2>Seabed and crossovers</h2>',
        "<p>Where passes cross, two passes see the same seabed: their depth difference "
        "(height RMS, robust spread) and the registered horizontal offset measure the "
        "navigation's consistency without a reference (docs/mapping.md); in a comparison "
        "each estimator's own passes are checked alike, the EKF against the smoother.</p>",
        seabed_figures.crossover_rows(content.seabed),
    ]
    if not any(m.crossings for m in content.seabed.values()):
        parts.append(
            "<p>The mission's passes do not cross (no two passes see the same seabed more than "
            "a minute apart): there is no crossover check, only the map.</p>"
        )
    single = len(content.seabed) == 1  # a comparison folds each estimator's crossings away
    for name, seabed_map in content.seabed.items():
        if seabed_map.crossings:
            parts.append(
                f"<details{' open' if single else ''}><summary>Crossings of {escape(name)} "
                f"({len(seabed_map.crossings)})</summary>"
                f"{seabed_figures.crossings_table(seabed_map, content.t0_ns)}</details>"
            )
    parts.extend(_figure_html(i, figure) for i, figure in numbered)
    parts.append("</section>")
    return "\n".join(parts)


def _contents(content: ReportContent) -> str:
    def link(figure: Figure) -> str:
        return f'<li><a href="#fig-{escape(figure.name)}">{escape(figure.title)}</a></li>'

    ordered = _ordered_figures(content)
    items = ['<li><a href="#metrics">Metrics</a></li>']
    items.extend(link(f) for f in ordered if not seabed_figures.is_seabed(f))
    if content.seabed:
        items.append('<li><a href="#seabed">Seabed and crossovers</a></li>')
        items.extend(link(f) for f in ordered if seabed_figures.is_seabed(f))
    if content.notes:
        items.append('<li><a href="#notes">Notes</a></li>')
    items.append('<li><a href="#repairs">Data repairs</a></li>')
    items.append('<li><a href="#inputs">Inputs</a></li>')
    return '<nav><ol class="toc">' + "".join(items) + "</ol></nav>"


def _repairs(content: ReportContent) -> str:
    """What ingestion repaired, dropped or flagged in the data (``summary.json``'s
    ``repairs``), or that it changed nothing."""
    if not content.repairs:
        body = "<p>The data was used as recorded: nothing was repaired, dropped or flagged.</p>"
    else:
        items = "".join(f"<li>{escape(note)}</li>" for note in content.repairs)
        body = (
            f"<p>{len(content.repairs)} changes to the recorded data before estimation "
            f"(<code>hydronav inspect</code> lists them with their counts):</p><ul>{items}</ul>"
        )
    return f'<section id="repairs"><h2>Data repairs</h2>{body}</section>'


def _metrics_table(content: ReportContent) -> str:
    rows = metric_rows(content)
    columns: tuple[_Column, ...]
    if isinstance(content.reference, TimedReference):
        columns = _TRAJECTORY_COLUMNS
    elif isinstance(content.reference, SurveyedPath):
        columns = _PATH_COLUMNS
    else:
        columns = _SUMMARY_COLUMNS
    if any("run_time_s" in row for row in rows):
        columns = (*columns, _RUN_TIME)
    best = {c.key: _best(rows, c) for c in columns if c.lower_is_better}
    judged = any("verdict" in row for row in rows)
    head = ("<th>verdict</th>" if judged else "") + "".join(
        f"<th>{escape(c.label)}</th>" for c in columns
    )
    lines = [
        '<div class="scroll"><table class="metrics">',
        f"<thead><tr><th>estimator</th>{head}</tr></thead>",
        "<tbody>",
    ]
    for row in rows:
        name = escape(str(row["estimator"]))
        if row["status"] != "ok":
            lines.append(
                f'<tr class="failed"><th>{name}</th><td colspan="{len(columns) + judged}">'
                f"{escape(str(row['status']))}: {escape(str(row['error']))}</td></tr>"
            )
            continue
        cells = "".join(_cell(row.get(c.key), c, best.get(c.key)) for c in columns)
        if judged:
            status = escape(str(row.get("verdict", "")))
            cells = f'<td class="verdict-{status}">{status}</td>{cells}'
        lines.append(f"<tr><th>{name}</th>{cells}</tr>")
    lines.append("</tbody></table></div>")
    if isinstance(content.reference, TimedReference):
        distance = next((r.get("distance_m") for r in rows if r.get("distance_m")), None)
        if distance is not None:
            lines.append(
                f'<p class="small">Distance travelled by the reference over the compared span: '
                f"{distance:.1f} m. Drift per 10 m: position error accrued while the reference "
                "travels 10 m. Best value per column in bold.</p>"
            )
    return "\n".join(lines)


def _best(rows: list[dict[str, Any]], column: _Column) -> float | None:
    values = [
        float(r[column.key]) for r in rows if r["status"] == "ok" and _is_number(r.get(column.key))
    ]
    return min(values) if len(values) > 1 else None


def _cell(value: Any, column: _Column, best: float | None) -> str:
    if not _is_number(value):
        return '<td class="na">n/a</td>'
    text = f"{float(value):.{column.digits}f}"
    if best is not None and float(value) == best:
        return f'<td class="best">{text}</td>'
    return f"<td>{text}</td>"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _figure_html(number: int, figure: Figure) -> str:
    encoded = base64.b64encode(figure.png).decode("ascii")
    return (
        f'<section id="fig-{escape(figure.name)}" class="figure">'
        f"<h2>{escape(figure.title)}</h2>"
        f'<figure><img src="data:image/png;base64,{encoded}" width="{figure.width_px}" '
        f'height="{figure.height_px}" alt="{escape(figure.title)}">'
        f"<figcaption>Figure {number}. {escape(figure.caption)}</figcaption></figure>"
        "</section>"
    )


def _inputs_table(content: ReportContent) -> str:
    inputs = content.inputs
    entries: list[tuple[str, str]] = [
        ("bags", "<br>".join(escape(b) for b in inputs.bags) or "n/a"),
        ("configuration", escape(inputs.config_path or "n/a")),
        ("configuration SHA-256", f"<code>{escape(inputs.config_sha256 or 'n/a')}</code>"),
        ("reference", escape(inputs.reference or "none")),
        ("alignment", escape(content.alignment.label)),
        ("hydronav version", escape(inputs.hydronav_version)),
        ("created", escape(inputs.created_utc)),
    ]
    if inputs.command:
        entries.append(("command", f"<code>{escape(inputs.command)}</code>"))
    body = "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in entries)
    return f'<section id="inputs"><h2>Inputs</h2><table class="inputs">{body}</table></section>'


_CSS = """
:root { color-scheme: light; }
body { margin: 0; background: #f4f5f7; color: #1d232b;
  font: 15px/1.5 -apple-system, "Segoe UI", Roboto, "DejaVu Sans", Helvetica, Arial, sans-serif; }
main { max-width: 1240px; margin: 0 auto; padding: 24px 20px 48px; background: #fff; }
h1 { font-size: 24px; margin: 0 0 6px; overflow-wrap: anywhere; }
h2 { font-size: 19px; margin: 30px 0 10px; padding-bottom: 4px; border-bottom: 1px solid #d8dde3; }
p.lede { margin: 0 0 12px; color: #4a5560; }
p.small { font-size: 13px; color: #4a5560; }
nav ol.toc { display: flex; flex-wrap: wrap; gap: 4px 18px; padding: 0; margin: 0 0 8px;
  list-style: none; font-size: 14px; }
nav a { color: #1f5fa8; text-decoration: none; }
nav a:hover { text-decoration: underline; }
div.scroll { overflow-x: auto; }
table { border-collapse: collapse; font-size: 13px; }
table.metrics th, table.metrics td { border: 1px solid #d8dde3; padding: 5px 8px; }
table.metrics thead th { background: #eef1f4; font-weight: 600; vertical-align: bottom;
  max-width: 110px; }
table.metrics tbody th { text-align: left; white-space: nowrap; background: #fafbfc; }
table.metrics td { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.metrics td.best { font-weight: 700; }
.verdict-ok { color: #1e7b34; font-weight: 600; }
.verdict-suspect { color: #a86400; font-weight: 600; }
.verdict-failed { color: #a4262c; font-weight: 700; }
ul.verdicts { padding-left: 20px; font-size: 14px; }
table.metrics td.na { color: #9aa3ab; }
table.metrics tr.failed td { text-align: left; color: #a4262c; white-space: normal; }
table.inputs th { text-align: left; padding: 4px 16px 4px 0; vertical-align: top;
  white-space: nowrap; }
table.inputs td { padding: 4px 0; overflow-wrap: anywhere; }
code { font-family: "DejaVu Sans Mono", Menlo, Consolas, monospace; font-size: 12px; }
figure { margin: 0; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #e3e6ea; }
figcaption { font-size: 13px; color: #4a5560; margin-top: 6px; }
ul { padding-left: 20px; }
details { margin: 8px 0; }
summary { cursor: pointer; font-weight: 600; font-size: 15px; }
details > div.scroll { margin-top: 6px; }
"""
