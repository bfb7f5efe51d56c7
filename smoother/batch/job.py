"""One mission: its bags and effective configuration -> its output folder + an outcome record.

:func:`run_mission` is what every executor runs (in a pool process or on a Dask
worker). It never raises for a problem of the mission itself: a
:class:`~smoother.errors.HydronavError` becomes a failed outcome with its
one-line message, any other exception a failed outcome with the exception's
type and message and the traceback in ``error.txt``. Only ``KeyboardInterrupt``
(and other ``BaseException``\\ s) propagate, after the staging folder has been
removed. The mission's folder is replaced atomically: a finished mission holds
the estimator's outputs plus ``config.toml`` (the effective configuration); a
failed one holds only ``error.txt``; an interrupted one keeps what it had.
"""

from __future__ import annotations

import functools
import math
import os
import socket
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from smoother.config.model import Config
from smoother.errors import HydronavError, OutputError
from smoother.output import atomic_output_dir

ERROR_FILE = "error.txt"
EFFECTIVE_CONFIG_FILE = "config.toml"
TRAJECTORY_FILE = "trajectory.tum"
TRAJECTORY_CSV_FILE = "trajectory.csv"


class Status(Enum):
    """Outcome of a mission."""

    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class MissionTask:
    """Everything a worker needs for one mission (small and picklable).

    ``config`` is the validated effective configuration (base merged with the
    mission's overrides); its ``raw`` document is written to the mission's
    ``config.toml``, in the layout and with the comments of ``config_template``
    (the base configuration's text) where they agree. ``report``: write the
    mission's ``report.html`` too.
    """

    mission_id: str
    paths: tuple[Path, ...]
    config: Config
    estimator: str
    output_dir: Path
    report: bool = True
    config_template: str | None = None


@dataclass(frozen=True)
class MissionMetrics:
    """The summary row of a finished mission (None where the estimator gives no value).

    ``duration_s`` mission length, s; ``distance_m`` horizontal distance
    travelled, m; ``dvl_availability`` fraction (0-1) of the mission's 1 s bins
    with a valid DVL report (None: no DVL data); ``mean_current_m_s`` magnitude
    of the mean horizontal water current c_n, m/s; ``final_position_sigma_m``
    horizontal 1-sigma position uncertainty at the end, m; ``verdict`` the result's
    verdict against its own inputs (``ok``, ``suspect``, ``failed``; None if not judged).
    """

    duration_s: float | None
    distance_m: float | None
    dvl_availability: float | None
    mean_current_m_s: float | None
    final_position_sigma_m: float | None
    verdict: str | None = None

    def to_json(self) -> dict[str, float | str | None]:
        """The manifest's record of these metrics."""
        return {
            "duration_s": self.duration_s,
            "distance_m": self.distance_m,
            "dvl_availability": self.dvl_availability,
            "mean_current_m_s": self.mean_current_m_s,
            "final_position_sigma_m": self.final_position_sigma_m,
            "verdict": self.verdict,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> MissionMetrics:
        """Inverse of :meth:`to_json`."""
        numbers = {
            key: _optional_float(data.get(key))
            for key in cls.__dataclass_fields__
            if key != "verdict"
        }
        verdict = data.get("verdict")
        return cls(**numbers, verdict=verdict if isinstance(verdict, str) else None)


@dataclass(frozen=True)
class MissionOutcome:
    """What a worker reports for one mission.

    ``elapsed_s``: wall time of the mission in its worker, s (None if the worker
    died); ``worker``: ``host:pid``.
    """

    mission_id: str
    status: Status
    elapsed_s: float | None
    error: str | None
    error_type: str | None
    metrics: MissionMetrics | None
    worker: str


ReconstructFunction = Callable[[tuple[Path, ...], Config, str, Path], dict[str, Any]]
"""``(bag paths, config, estimator name, output folder) -> summary dict``; writes the
estimator's files into the (existing, empty) output folder."""

JobFunction = Callable[[MissionTask], MissionOutcome]


def reconstruct_folder(
    paths: tuple[Path, ...], config: Config, estimator: str, out_dir: Path, *, report: bool
) -> dict[str, Any]:
    """The product's :data:`ReconstructFunction`:
    :func:`smoother.pipeline.reconstruct.reconstruct_mission`, with the mission's
    ``report.html`` when ``report``."""
    from smoother.pipeline.reconstruct import reconstruct_mission
    from smoother.report.mission import MissionReport

    writer = MissionReport() if report else None
    return reconstruct_mission(paths, config, estimator, out_dir, report=writer).summary


def run_mission(
    task: MissionTask, *, reconstruct: ReconstructFunction | None = None
) -> MissionOutcome:
    """Reconstruct one mission into ``task.output_dir`` and report how it went.

    ``reconstruct`` defaults to :func:`reconstruct_folder`.
    """
    started = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        metrics = _reconstruct(task, reconstruct)
    except HydronavError as err:
        return _failed(
            task,
            started=started,
            worker=worker,
            message=str(err),
            error_type=type(err).__name__,
            trace=None,
        )
    except Exception as err:
        message = f"{type(err).__name__}: {err}"
        return _failed(
            task,
            started=started,
            worker=worker,
            message=message,
            error_type=type(err).__name__,
            trace=traceback.format_exc(),
        )
    return MissionOutcome(
        mission_id=task.mission_id,
        status=Status.DONE,
        elapsed_s=time.perf_counter() - started,
        error=None,
        error_type=None,
        metrics=metrics,
        worker=worker,
    )


def _reconstruct(task: MissionTask, reconstruct: ReconstructFunction | None) -> MissionMetrics:
    from smoother.config.toml_text import dumps

    if reconstruct is None:
        reconstruct = functools.partial(reconstruct_folder, report=task.report)
    with atomic_output_dir(task.output_dir, overwrite=True) as staging:
        summary = reconstruct(task.paths, task.config, task.estimator, staging)
        (staging / EFFECTIVE_CONFIG_FILE).write_text(
            dumps(task.config.raw, template=task.config_template), encoding="utf-8"
        )
        return metrics_from_summary(summary)


def _failed(
    task: MissionTask,
    *,
    started: float,
    worker: str,
    message: str,
    error_type: str,
    trace: str | None,
) -> MissionOutcome:
    line = message.splitlines()[0] if message.strip() else error_type
    problem = write_error_folder(task.output_dir, message, trace)
    return MissionOutcome(
        mission_id=task.mission_id,
        status=Status.FAILED,
        elapsed_s=time.perf_counter() - started,
        error=line if problem is None else f"{line} ({problem})",
        error_type=error_type,
        metrics=None,
        worker=worker,
    )


def write_error_folder(output_dir: Path, message: str, trace: str | None) -> str | None:
    """Replace ``output_dir`` atomically by a folder holding only ``error.txt``.

    ``error.txt`` is the message, then (for unexpected errors) a blank line and
    the traceback. Returns None, or why the file could not be written.
    """
    try:
        with atomic_output_dir(output_dir, overwrite=True) as staging:
            text = message + "\n" + ("" if trace is None else "\n" + trace)
            (staging / ERROR_FILE).write_text(text, encoding="utf-8")
    except (OSError, OutputError) as err:
        return f"{ERROR_FILE} could not be written: {err}"
    return None


def metrics_from_summary(summary: dict[str, Any]) -> MissionMetrics:
    """The summary row from the summary dict of
    :func:`smoother.pipeline.reconstruct.reconstruct_mission`."""
    return MissionMetrics(
        duration_s=_optional_float(summary.get("duration_s")),
        distance_m=_optional_float(summary.get("distance_m")),
        dvl_availability=_optional_float(summary.get("dvl_availability")),
        mean_current_m_s=_optional_float(summary.get("mean_current_m_s")),
        final_position_sigma_m=_optional_float(summary.get("final_position_sigma_m")),
        verdict=_verdict_status(summary.get("verdict")),
    )


def _verdict_status(verdict: Any) -> str | None:
    status = verdict.get("status") if isinstance(verdict, dict) else None
    return status if isinstance(status, str) else None


def _optional_float(value: Any) -> float | None:
    if value is None or isinstance(value, bool):
        return None
    number = float(value)
    return number if math.isfinite(number) else None
