"""The smoother's files in ``OUT/`` (all written atomically, each with a header row of units).

- ``trajectory.tum``, ``trajectory.csv``: the smoothed keyframes with marginal
  sigmas and the water current (:func:`smoother.estimate.write_trajectory`;
  ``trajectory.tum`` has the conventions of the simulator's ``truth.tum``).
- ``causal.tum``, ``causal.csv``: the as-it-arrived estimate (each keyframe
  right after its update in the fixed-lag pass) with iSAM2's sigmas.
- ``current.csv``: ``t_ns``, ``c_n`` (north, east, down, m/s) and its sigmas.
- ``dvl_residuals.csv``: ``t_ns``, residual ``y - h(x)`` in the DVL frame
  (m/s), whitened residual (sigmas), NIS, outlier flag (1: whitened norm above
  the threshold, down-weighted by the robust kernel).
- ``mag_residuals.csv``: the same for the magnetometer (rad: the yaw, or the
  two tangent components of the field direction).
- ``calibration.json``: model scales, DVL scale factor (with sigmas), final
  IMU biases.
- ``summary.json``: duration, distance travelled, DVL availability,
  keyframes, time per stage, notes (see :mod:`smoother.graph.run`).
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.calibration import CALIBRATION_JSON
from smoother.errors import OutputError
from smoother.estimate import (
    Estimate,
    InnovationLog,
    InnovationStatus,
    format_trajectory_csv,
    write_summary,
    write_trajectory,
)
from smoother.graph.run import SmootherResult
from smoother.output import write_text_atomic
from smoother.tum import format_tum

FloatArray = NDArray[np.float64]

CAUSAL_TUM = "causal.tum"
CAUSAL_CSV = "causal.csv"
CURRENT_CSV = "current.csv"
DVL_RESIDUALS_CSV = "dvl_residuals.csv"
MAG_RESIDUALS_CSV = "mag_residuals.csv"
AHRS_RESIDUALS_CSV = "ahrs_residuals.csv"


def _table(header: Sequence[str], t_ns: NDArray[np.int64], columns: list[FloatArray]) -> str:
    out = io.StringIO()
    out.write(",".join(["t_ns", *header]) + "\n")
    values = np.column_stack(columns) if columns else np.zeros((len(t_ns), 0))
    body = np.char.mod("%.9g", values)
    for t, row in zip(t_ns.tolist(), body.tolist(), strict=True):
        out.write(f"{t}," + ",".join(row) + "\n")
    return out.getvalue()


def current_csv(estimate: Estimate) -> str:
    """``current.csv`` text: the current and its 1-sigma per NED axis."""
    if estimate.c_n is None or estimate.cov_c_n is None:
        raise OutputError("the estimate has no water current to write")
    sigma = np.sqrt(np.maximum(np.einsum("nii->ni", estimate.cov_c_n), 0.0))
    header = [f"c_n_{a} [m/s]" for a in ("north", "east", "down")]
    header += [f"sigma_c_n_{a} [m/s]" for a in ("north", "east", "down")]
    return _table(header, estimate.t_ns, [estimate.c_n, sigma])


def residuals_csv(log: InnovationLog, axes: Sequence[str], unit: str) -> str:
    """A residual file: residual, whitened residual, NIS, outlier flag, one row per report."""
    header = [f"residual_{a} [{unit}]" for a in axes]
    header += [f"whitened_{a} [sigma]" for a in axes]
    header += ["nis [1]", "outlier [0/1]"]
    outlier = (log.status == InnovationStatus.GATED).astype(np.float64)
    columns = [log.innovation, log.innovation / log.sigma, log.nis[:, None], outlier[:, None]]
    return _table(header, log.t_ns, columns)


def smoother_files(result: SmootherResult) -> dict[str, str]:
    """The text of every file beyond ``trajectory.*`` and ``summary.json``, by file name."""
    causal = result.causal
    files = {
        CAUSAL_TUM: format_tum(causal.t_ns, causal.p_n, causal.q_nb_wxyz),
        CAUSAL_CSV: format_trajectory_csv(causal),
        CURRENT_CSV: current_csv(result.smoothed),
        CALIBRATION_JSON: json.dumps(_json_ready(result.calibration), indent=2, sort_keys=True)
        + "\n",
    }
    innovations = result.smoothed.innovations
    if "dvl" in innovations:
        files[DVL_RESIDUALS_CSV] = residuals_csv(innovations["dvl"], ("x", "y", "z"), "m/s")
    if "mag" in innovations:
        log = innovations["mag"]
        axes = ("yaw",) if log.innovation.shape[1] == 1 else ("direction_1", "direction_2")
        files[MAG_RESIDUALS_CSV] = residuals_csv(log, axes, "rad")
    if "ahrs" in innovations:
        ahrs = innovations["ahrs"]
        ahrs_axes = ("yaw",) if ahrs.innovation.shape[1] == 1 else ("north", "east", "down")
        files[AHRS_RESIDUALS_CSV] = residuals_csv(ahrs, ahrs_axes, "rad")
    return files


def _json_ready(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_ready(value.item())
    return value


def write_outputs(out_dir: Path, result: SmootherResult) -> None:
    """Write every smoother file into the existing folder ``out_dir`` (module docstring)."""
    out_dir = Path(out_dir)
    write_trajectory(out_dir, result.smoothed)
    try:
        for name, text in smoother_files(result).items():
            write_text_atomic(out_dir / name, text)
    except OSError as err:
        raise OutputError(
            f"cannot write the smoother outputs into {out_dir}: {err.strerror}"
        ) from err
    write_summary(out_dir, result.summary)
