"""The metrics of a report as rows: for its HTML table, ``metrics.json`` and ``metrics.csv``.

One row per estimator, in the order they were run: ``status`` is ``ok``,
``failed`` (the estimator raised; ``error`` says why) or ``not evaluated``
(an estimate exists but could not be compared with the reference). Metric
keys are those of :class:`~smoother.evaluation.metrics.TrajectoryMetrics` or
:class:`~smoother.evaluation.metrics.PathMetrics`, plus every estimate's
``final_sigma_horizontal_m`` and ``duration_s`` and the ``run_time_s`` when known; a
mapped estimate's crossover check (``crossings``, ``crossings_determined``,
``crossover_height_rms_m``, ``crossover_offset_rms_m``:
:func:`~smoother.mapping.seabed_map.crossover_summary`).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from smoother.mapping.seabed_map import crossover_summary
from smoother.output import write_text_atomic
from smoother.report.content import ReportContent

METRICS_JSON = "metrics.json"
METRICS_CSV = "metrics.csv"


def metric_rows(content: ReportContent) -> list[dict[str, Any]]:
    """One flat row per estimator (see the module docstring)."""
    rows: list[dict[str, Any]] = []
    for name in [*content.estimates, *content.failures]:
        row: dict[str, Any] = {"estimator": name}
        estimate = content.estimates.get(name)
        if estimate is None:
            row.update(status="failed", error=content.failures[name])
        else:
            evaluation = content.evaluations.get(name)
            problem = content.unevaluated.get(name)
            row["status"] = "not evaluated" if problem is not None else "ok"
            row["error"] = problem
            row["duration_s"] = estimate.duration_s
            row["final_sigma_horizontal_m"] = estimate.final_horizontal_sigma_m()
            if evaluation is not None:
                metrics = evaluation.metrics.as_dict()
                transform = metrics.pop("alignment_transform", None)
                row.update(metrics)
                if isinstance(transform, dict):
                    row.update({f"alignment_{k}": v for k, v in transform.items()})
        if name in content.seabed:
            crossovers = crossover_summary(content.seabed[name].crossings)
            row["crossings"] = crossovers["count"]
            row["crossings_determined"] = crossovers["determined"]
            row["crossover_height_rms_m"] = crossovers["height_rms_m"]
            row["crossover_offset_rms_m"] = crossovers["offset_rms_m"]
        if name in content.verdicts:
            row["verdict"] = content.verdicts[name].status.value
        if name in content.run_times_s:
            row["run_time_s"] = content.run_times_s[name]
        rows.append(row)
    return rows


def metrics_document(content: ReportContent) -> dict[str, Any]:
    """The content of ``metrics.json``."""
    reference = content.reference
    document: dict[str, Any] = _finite(
        {
            "reference": None if reference is None else reference.description,
            "alignment": content.alignment.value,
            "inputs": content.inputs.as_dict(),
            "estimators": metric_rows(content),
            "notes": list(content.notes),
        }
    )
    return document


def metrics_csv(content: ReportContent) -> str:
    """The content of ``metrics.csv``: a header of every key any row has, then the rows."""
    rows = _finite(metric_rows(content))
    keys: list[str] = []
    for row in rows:
        keys.extend(k for k in row if k not in keys)
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_cell(row.get(k)) for k in keys})
    return out.getvalue()


def write_metrics(out_dir: Path, content: ReportContent) -> None:
    """Write ``metrics.json`` and ``metrics.csv`` into the folder ``out_dir``."""
    folder = Path(out_dir)
    text = json.dumps(metrics_document(content), indent=2) + "\n"
    write_text_atomic(folder / METRICS_JSON, text)
    write_text_atomic(folder / METRICS_CSV, metrics_csv(content))


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, list):
        return " ".join(str(v) for v in value)
    return value


def _finite(value: Any) -> Any:
    """The same structure with non-finite floats replaced by ``None`` (valid JSON)."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
