"""``OUT/summary.csv`` and ``OUT/index.html``: one row per mission of the archive.

Status per row: ``done`` (a result of the current inputs and configuration),
``failed`` (the last attempt failed: ``error`` says why, ``error.txt`` in the
mission's folder has the details) or ``pending`` (not processed yet, e.g. the
run was interrupted). Metrics are empty where the estimator gives no value
(e.g. the mean current of an estimator without a current state).
"""

from __future__ import annotations

import csv
import html
import io
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

from smoother.batch.job import ERROR_FILE, TRAJECTORY_CSV_FILE, TRAJECTORY_FILE, MissionMetrics
from smoother.output import write_text_atomic

SUMMARY_FILE = "summary.csv"
INDEX_FILE = "index.html"
REPORT_FILE = "report.html"

COLUMNS = (
    "mission",
    "duration_s",
    "distance_m",
    "dvl_availability",
    "mean_current_m_s",
    "final_position_sigma_m",
    "verdict",
    "status",
    "elapsed_s",
    "error",
)


@dataclass(frozen=True)
class SummaryRow:
    """One mission's line in the summary."""

    mission_id: str
    folder: str
    status: str
    metrics: MissionMetrics | None
    elapsed_s: float | None
    error: str | None


def _number(value: float | None, digits: int) -> str:
    return "" if value is None else f"{value:.{digits}f}"


def _cells(row: SummaryRow) -> list[str]:
    m = row.metrics
    return [
        row.mission_id,
        _number(None if m is None else m.duration_s, 3),
        _number(None if m is None else m.distance_m, 3),
        _number(None if m is None else m.dvl_availability, 4),
        _number(None if m is None else m.mean_current_m_s, 4),
        _number(None if m is None else m.final_position_sigma_m, 4),
        "" if m is None or m.verdict is None else m.verdict,
        row.status,
        _number(row.elapsed_s, 2),
        row.error or "",
    ]


def format_summary_csv(rows: list[SummaryRow]) -> str:
    """The CSV text: a header of :data:`COLUMNS` (units in the names), one line per row."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COLUMNS)
    writer.writerows(_cells(row) for row in rows)
    return buffer.getvalue()


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; }
table { border-collapse: collapse; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: right; }
th { background: #f0f0f0; }
td.id, td.error { text-align: left; }
tr.failed td { background: #fdecea; }
tr.pending td { color: #888; }
"""


def _links(out_dir: Path, row: SummaryRow) -> str:
    folder = out_dir / row.folder
    names = [
        (REPORT_FILE, "report"),
        (TRAJECTORY_FILE, "trajectory.tum"),
        (TRAJECTORY_CSV_FILE, "trajectory.csv"),
        (ERROR_FILE, "error.txt"),
    ]
    links = [
        f'<a href="{quote(row.folder)}/{name}">{label}</a>'
        for name, label in names
        if (folder / name).is_file()
    ]
    return " ".join(links)


def format_index_html(out_dir: Path, rows: list[SummaryRow], title: str) -> str:
    """A self-contained page: counts, then a table of every mission with links to its files."""
    counts = {s: sum(r.status == s for r in rows) for s in ("done", "failed", "pending")}
    header = "".join(f"<th>{html.escape(c)}</th>" for c in (*COLUMNS, "files"))
    body = []
    for row in rows:
        cells = _cells(row)
        tds = [f'<td class="id">{html.escape(cells[0])}</td>']
        tds += [f"<td>{html.escape(c)}</td>" for c in cells[1:-1]]
        tds.append(f'<td class="error">{html.escape(cells[-1])}</td>')
        tds.append(f'<td class="id">{_links(out_dir, row)}</td>')
        body.append(f'<tr class="{html.escape(row.status)}">{"".join(tds)}</tr>')
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{html.escape(title)}</h1>"
        f"<p>{len(rows)} missions: {counts['done']} done, {counts['failed']} failed, "
        f"{counts['pending']} pending. Machine-readable: "
        f'<a href="{SUMMARY_FILE}">{SUMMARY_FILE}</a>.</p>'
        f"<table><thead><tr>{header}</tr></thead><tbody>{''.join(body)}</tbody></table>"
        "</body></html>\n"
    )


def write_summary(out_dir: Path, rows: list[SummaryRow], title: str) -> None:
    """Write ``summary.csv`` and ``index.html`` into ``out_dir`` atomically."""
    write_text_atomic(out_dir / SUMMARY_FILE, format_summary_csv(rows))
    write_text_atomic(out_dir / INDEX_FILE, format_index_html(out_dir, rows, title))
