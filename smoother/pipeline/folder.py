"""One estimator's output folder, the same for ``reconstruct``, ``compare`` and ``batch``.

The folder holds ``trajectory.tum`` and ``trajectory.csv``, the estimator's
own files (``Estimate.files``: the smoother's causal estimate, current,
residuals, calibration), ``trajectory_geodetic.csv`` when the configuration has
a geodetic ``[origin]``, and ``summary.json``: the estimator's facts
(``Estimate.summary``), the mission's (:func:`smoother.pipeline.summary.mission_summary`),
the verdict on the result against its own inputs (``verdict``:
:func:`smoother.evaluation.verdict.judge`), the estimator's name and options, and the
caller's ``fields``.
"""

from __future__ import annotations

from collections.abc import Mapping
from contextlib import nullcontext
from pathlib import Path
from typing import Any

from smoother.config.model import Config
from smoother.estimate import (
    Estimate,
    EstimatorOptions,
    write_estimate_files,
    write_summary,
    write_trajectory,
)
from smoother.evaluation.verdict import Verdict, judge
from smoother.geodetic import GEODETIC_CSV, geodetic_csv
from smoother.output import write_text_atomic
from smoother.pipeline.summary import mission_summary
from smoother.pipeline.timing import StageClock
from smoother.streams import SensorData


def write_estimator_folder(
    folder: Path,
    estimate: Estimate,
    *,
    estimator: str,
    data: SensorData,
    config: Config,
    options: EstimatorOptions,
    fields: Mapping[str, Any],
    clock: StageClock | None = None,
    verdict: Verdict | None = None,
) -> dict[str, Any]:
    """Write the outputs of ``estimate`` into the existing folder ``folder`` and return the
    summary written to ``summary.json``.

    With ``clock``, writing the files is timed as its ``write`` stage and the
    summary's ``timing_s`` is the clock's timings (``fields`` may give its own
    ``timing_s`` otherwise). ``verdict``: one already judged (else judged here).
    """
    if verdict is None:
        verdict = judge(estimate, data, config, options)
    with nullcontext() if clock is None else clock.stage("write"):
        write_trajectory(folder, estimate)
        write_estimate_files(folder, estimate)
        if config.origin is not None:
            write_text_atomic(
                Path(folder) / GEODETIC_CSV,
                geodetic_csv(estimate.t_ns, estimate.p_n, estimate.sigma_p_n, config.origin),
            )
    summary: dict[str, Any] = {
        **estimate.summary,
        **mission_summary(estimate, data, config, options),
        "estimator": estimator,
        "options": options.to_json(),
        "verdict": verdict.to_json(),
        **fields,
    }
    if clock is not None:
        summary["timing_s"] = clock.timings()
    write_summary(folder, summary)
    return summary
