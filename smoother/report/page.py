"""A plain report page: a title, paragraphs, warnings, tables and line figures, as one
self-contained HTML file (the report's CSS, figures embedded as PNG).

For results that are not a trajectory comparison (e.g. the fit report of
``hydronav calibrate model``): the caller fills a :class:`Page` with text and numbers;
:func:`line_figure` draws time series panels in the report's figure style.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from html import escape
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from smoother.errors import OutputError
from smoother.output import write_text_atomic
from smoother.report.figures import Figure, _finish, _new_figure, _time_series_axes
from smoother.report.html import _CSS, _figure_html

FloatArray = NDArray[np.float64]

_PANEL_HEIGHT_IN = 2.2


@dataclass(frozen=True)
class Table:
    """A table: ``header`` cells and ``rows`` of text cells (numbers already formatted)."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    note: str = ""


@dataclass(frozen=True)
class Line:
    """One line of a panel: ``t_s`` (s) and ``values``; ``style`` a matplotlib format."""

    label: str
    t_s: FloatArray
    values: FloatArray
    style: str = "-"


@dataclass(frozen=True)
class Panel:
    """A time series panel: its y label and lines."""

    ylabel: str
    lines: tuple[Line, ...]


@dataclass(frozen=True)
class Page:
    """Everything on a page, in order: lede paragraphs, warnings, tables, figures, inputs
    (label, value) pairs."""

    title: str
    lede: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    tables: tuple[Table, ...] = ()
    figures: tuple[Figure, ...] = ()
    inputs: tuple[tuple[str, str], ...] = field(default=())


def line_figure(name: str, title: str, caption: str, panels: tuple[Panel, ...]) -> Figure:
    """Panels stacked over a shared time axis (seconds)."""
    fig = _new_figure(0.6 + _PANEL_HEIGHT_IN * len(panels))
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels, strict=True):
        for line in panel.lines:
            ax.plot(line.t_s, line.values, line.style, label=line.label, linewidth=1.0)
        _time_series_axes(ax, panel.ylabel)
    return _finish(fig, name, title, caption)


def render_page(page: Page) -> str:
    """The HTML document of ``page``."""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en">',
        '<head><meta charset="utf-8">',
        f"<title>{escape(page.title)}</title>",
        f"<style>{_CSS}</style></head>",
        "<body><main>",
        f"<h1>{escape(page.title)}</h1>",
        *(f'<p class="lede">{escape(text)}</p>' for text in page.lede),
    ]
    if page.warnings:
        parts.append('<ul class="verdicts">')
        parts.extend(
            f'<li><span class="verdict-suspect">warning</span> {escape(w)}</li>'
            for w in page.warnings
        )
        parts.append("</ul>")
    parts.extend(_table_html(table) for table in page.tables)
    parts.extend(_figure_html(i, figure) for i, figure in enumerate(page.figures, start=1))
    if page.inputs:
        body = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in page.inputs)
        parts.append(f'<section><h2>Inputs</h2><table class="inputs">{body}</table></section>')
    parts.append("</main></body></html>")
    return "\n".join(parts) + "\n"


def write_page(path: Path, page: Page) -> None:
    """Write :func:`render_page` to ``path`` atomically."""
    try:
        write_text_atomic(path, render_page(page))
    except OSError as err:
        raise OutputError(f"cannot write the report {path}: {err.strerror}") from err


def _table_html(table: Table) -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in table.header)
    rows = "".join(
        "<tr>"
        + f"<th>{escape(row[0])}</th>"
        + "".join(f"<td>{escape(cell)}</td>" for cell in row[1:])
        + "</tr>"
        for row in table.rows
    )
    note = f'<p class="small">{escape(table.note)}</p>' if table.note else ""
    return (
        f"<section><h2>{escape(table.title)}</h2>"
        f'<div class="scroll"><table class="metrics"><thead><tr>{head}</tr></thead>'
        f"<tbody>{rows}</tbody></table></div>{note}</section>"
    )
