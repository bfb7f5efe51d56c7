"""The one result type of every estimator, its options, and its files.

An :class:`Estimate` is a trajectory at output stamps (integer ns, the
measurement time of the input data):

- ``p_n`` (N, 3): position of the body origin, m, local NED.
- ``q_nb_wxyz`` (N, 4): attitude, body (FRD) to NED, unit, scalar first.
- ``v_n`` (N, 3): velocity over ground, m/s, NED; ``v_b`` (N, 3) the same in body axes.
- ``cov_p_n`` (N, 3, 3), m^2, NED; ``cov_v_n`` (N, 3, 3), (m/s)^2, NED.
- ``cov_theta_b`` (N, 3, 3), rad^2: covariance of the attitude error as a
  rotation vector in the *body* frame, ``R_nb_true = R_nb_est Exp(dtheta_b)``
  (the right perturbation of GTSAM's ``Rot3``/``Pose3``).
- ``c_n`` (N, 3) water current, m/s, NED, and ``cov_c_n`` (N, 3, 3): ``None`` for
  estimators without a current state.
- ``innovations``: per sensor, an :class:`InnovationLog`.
- ``summary``: free-form, JSON-serialisable facts about the run.
- ``files``: further text outputs of the estimator (file name -> content, e.g. a
  smoother's ``current.csv``), written beside the trajectory by
  :func:`smoother.pipeline.reconstruct.reconstruct_mission`.

Files (:func:`write_trajectory`): ``trajectory.tum`` through :mod:`smoother.tum`
(same conventions as the simulator's ``truth.tum``: header-stamp seconds, NED
position of the body origin, ``q_nb_xyzw``), and ``trajectory.csv`` with one
header row of names and units (see :data:`CSV_COLUMNS`); :func:`read_trajectory_csv`
reads it back; :func:`write_estimate_files` writes ``Estimate.files``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import IntEnum
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from smoother.calibration import ModelCalibration
from smoother.config.model import Config
from smoother.errors import HydronavError, OutputError
from smoother.output import write_text_atomic
from smoother.progress import Progress
from smoother.streams import SensorData
from smoother.tum import write_tum

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

TRAJECTORY_TUM = "trajectory.tum"
TRAJECTORY_CSV = "trajectory.csv"
SUMMARY_JSON = "summary.json"


class InnovationStatus(IntEnum):
    """What happened to one measurement."""

    FUSED = 0  # used in a measurement update
    GATED = 1  # evaluated, rejected by the chi-square innovation gate
    INVALID = 2  # flagged invalid by the source (e.g. DVL bottom lock lost): not evaluated
    MONITORED = 3  # evaluated against the prediction but not fused (sensor switched off)


@dataclass(frozen=True)
class InnovationLog:
    """Innovations ``y - h(x_pred)`` of one sensor, in the sensor's measurement units.

    ``innovation`` (M, d) and ``sigma`` (M, d) = sqrt(diag(H P H^T + R)) per row;
    ``nis`` (M,) = ``r^T S^-1 r``; ``status`` (M,) :class:`InnovationStatus` values.
    Rows that were not evaluated hold NaN. ``nis_dof`` is the expected mean of
    ``nis`` for a consistent filter (the magnetometer's unit-vector measurement
    has 2 informative directions of its 3 components).
    """

    sensor: str
    t_ns: Int64Array
    innovation: FloatArray
    sigma: FloatArray
    nis: FloatArray
    status: NDArray[np.int8]
    nis_dof: int

    @property
    def accepted(self) -> NDArray[np.bool_]:
        """Which measurements were fused."""
        result: NDArray[np.bool_] = self.status == InnovationStatus.FUSED
        return result

    def counts(self) -> dict[str, int]:
        """Number of measurements per status, by status name (lower case)."""
        return {s.name.lower(): int(np.count_nonzero(self.status == s)) for s in InnovationStatus}

    def selected(self, rows: NDArray[np.bool_]) -> InnovationLog:
        """The log restricted to ``rows``."""
        return replace(
            self,
            t_ns=self.t_ns[rows],
            innovation=self.innovation[rows],
            sigma=self.sigma[rows],
            nis=self.nis[rows],
            status=self.status[rows],
        )


@dataclass(frozen=True)
class Estimate:
    """A trajectory with uncertainty (see the module docstring for frames and units)."""

    estimator: str
    t_ns: Int64Array
    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    v_b: FloatArray
    cov_p_n: FloatArray
    cov_v_n: FloatArray
    cov_theta_b: FloatArray
    c_n: FloatArray | None = None
    cov_c_n: FloatArray | None = None
    innovations: Mapping[str, InnovationLog] = field(default_factory=dict)
    summary: Mapping[str, Any] = field(default_factory=dict)
    files: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.t_ns.shape[0]
        expected = {
            "p_n": (self.p_n, (n, 3)),
            "q_nb_wxyz": (self.q_nb_wxyz, (n, 4)),
            "v_n": (self.v_n, (n, 3)),
            "v_b": (self.v_b, (n, 3)),
            "cov_p_n": (self.cov_p_n, (n, 3, 3)),
            "cov_v_n": (self.cov_v_n, (n, 3, 3)),
            "cov_theta_b": (self.cov_theta_b, (n, 3, 3)),
        }
        if self.c_n is not None or self.cov_c_n is not None:
            if self.c_n is None or self.cov_c_n is None:
                raise ValueError("Estimate: c_n and cov_c_n come together")
            expected["c_n"] = (self.c_n, (n, 3))
            expected["cov_c_n"] = (self.cov_c_n, (n, 3, 3))
        for name, (value, shape) in expected.items():
            if value.shape != shape:
                raise ValueError(f"Estimate.{name} has shape {value.shape}, expected {shape}")
        if n > 1 and np.any(np.diff(self.t_ns) <= 0):
            raise ValueError("Estimate.t_ns must be strictly increasing")
        reserved = {TRAJECTORY_TUM, TRAJECTORY_CSV, SUMMARY_JSON}
        for name in self.files:
            if name in reserved or Path(name).name != name:
                raise ValueError(f"Estimate.files: {name!r} is not a free plain file name")

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def sigma_p_n(self) -> FloatArray:
        """Position 1-sigma per NED axis (N, 3), m."""
        return _diag_sigma(self.cov_p_n)

    @property
    def sigma_v_n(self) -> FloatArray:
        """Velocity 1-sigma per NED axis (N, 3), m/s."""
        return _diag_sigma(self.cov_v_n)

    @property
    def sigma_theta_b(self) -> FloatArray:
        """Attitude 1-sigma per body axis (N, 3), rad."""
        return _diag_sigma(self.cov_theta_b)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last output stamp, s."""
        return float(self.t_ns[-1] - self.t_ns[0]) * 1e-9 if len(self) else 0.0

    def distance_travelled_m(self) -> float:
        """Horizontal path length of ``p_n`` (north, east), m."""
        steps = np.diff(self.p_n[:, :2], axis=0)
        return float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))

    def final_horizontal_sigma_m(self) -> float:
        """sqrt(var_north + var_east) at the last stamp, m."""
        last = self.cov_p_n[-1]
        return float(math.sqrt(max(0.0, last[0, 0] + last[1, 1])))

    def decimated(self, rate_hz: float) -> Estimate:
        """The first output at or after each multiple of ``1 / rate_hz`` from the start,
        plus the last one; innovation logs are kept whole."""
        if rate_hz <= 0.0:
            raise ValueError(f"decimation rate must be positive, got {rate_hz} Hz")
        return self._rows(decimation_mask(self.t_ns, rate_hz))

    def _rows(self, rows: NDArray[np.bool_]) -> Estimate:
        return replace(
            self,
            t_ns=self.t_ns[rows],
            p_n=self.p_n[rows],
            q_nb_wxyz=self.q_nb_wxyz[rows],
            v_n=self.v_n[rows],
            v_b=self.v_b[rows],
            cov_p_n=self.cov_p_n[rows],
            cov_v_n=self.cov_v_n[rows],
            cov_theta_b=self.cov_theta_b[rows],
            c_n=None if self.c_n is None else self.c_n[rows],
            cov_c_n=None if self.cov_c_n is None else self.cov_c_n[rows],
        )


def decimation_mask(t_ns: Int64Array, rate_hz: float) -> NDArray[np.bool_]:
    """Rows of the first stamp at or after each multiple of ``1 / rate_hz`` from ``t_ns[0]``,
    and the last row."""
    mask = np.zeros(t_ns.shape[0], dtype=bool)
    if t_ns.shape[0] == 0:
        return mask
    period_ns = round(1e9 / rate_hz)
    slot = (t_ns - t_ns[0]) // period_ns
    mask[0] = True
    mask[1:] = slot[1:] != slot[:-1]
    mask[-1] = True
    return mask


def _diag_sigma(cov: FloatArray) -> FloatArray:
    sigma: FloatArray = np.sqrt(np.maximum(np.einsum("nii->ni", cov), 0.0))
    return sigma


@dataclass(frozen=True)
class EstimatorOptions:
    """Options every estimator accepts (an estimator rejects what it cannot honour).

    ``extended``: add IMU bias states (EKFs; the smoother always has them).
    ``use_dvl``, ``use_hydro``: ``None`` means the estimator's default.
    ``use_mag``: fuse the magnetometer. ``dvl_outages_s``: (start, end) seconds
    from the mission start during which DVL reports are ignored (simulated
    outages). ``output_rate_hz``: trajectory output rate (``None``: every
    filter epoch). ``model_calibration``: hydrodynamic model scales from an
    earlier mission's ``calibration.json`` (the smoother starts from them; the
    EKFs do not use them).
    """

    extended: bool = False
    use_dvl: bool | None = None
    use_hydro: bool | None = None
    use_mag: bool = True
    dvl_outages_s: tuple[tuple[float, float], ...] = ()
    output_rate_hz: float | None = 10.0
    model_calibration: ModelCalibration | None = None

    def to_json(self) -> dict[str, Any]:
        """The options as written into ``summary.json``."""
        return {
            "extended": self.extended,
            "use_dvl": self.use_dvl,
            "use_hydro": self.use_hydro,
            "use_mag": self.use_mag,
            "dvl_outages_s": [list(o) for o in self.dvl_outages_s],
            "output_rate_hz": self.output_rate_hz,
            "model_calibration": (
                None if self.model_calibration is None else self.model_calibration.to_json()
            ),
        }


class Estimator(Protocol):
    """What the registry of :mod:`smoother.pipeline.registry` holds: data + config -> estimate."""

    def __call__(
        self,
        data: SensorData,
        config: Config,
        options: EstimatorOptions,
        *,
        progress: Progress | None = None,
    ) -> Estimate:
        """Estimate the trajectory of one mission; report stages to ``progress`` if given."""
        ...


# --- files ---------------------------------------------------------------------------------

_AXES_N = ("north", "east", "down")
_AXES_B = ("x", "y", "z")


def _names(prefix: str, axes: tuple[str, ...], unit: str) -> list[str]:
    return [f"{prefix}_{axis} [{unit}]" for axis in axes]


#: The columns of ``trajectory.csv`` (names with units in brackets), in order; the
#: current columns follow only when the estimate has a current.
CSV_COLUMNS: tuple[str, ...] = tuple(
    ["t_ns"]
    + _names("p_n", _AXES_N, "m")
    + [f"q_nb_wxyz_{c}" for c in "wxyz"]
    + _names("v_n", _AXES_N, "m/s")
    + _names("v_b", _AXES_B, "m/s")
    + _names("sigma_p_n", _AXES_N, "m")
    + _names("sigma_v_n", _AXES_N, "m/s")
    + _names("sigma_theta_b", _AXES_B, "rad")
)
CURRENT_CSV_COLUMNS: tuple[str, ...] = tuple(
    _names("c_n", _AXES_N, "m/s") + _names("sigma_c_n", _AXES_N, "m/s")
)


def format_trajectory_csv(estimate: Estimate) -> str:
    """The text of ``trajectory.csv`` (sigmas are the square roots of the diagonals)."""
    blocks = [
        estimate.p_n,
        estimate.q_nb_wxyz,
        estimate.v_n,
        estimate.v_b,
        estimate.sigma_p_n,
        estimate.sigma_v_n,
        estimate.sigma_theta_b,
    ]
    header = list(CSV_COLUMNS)
    if estimate.c_n is not None and estimate.cov_c_n is not None:
        blocks += [estimate.c_n, _diag_sigma(estimate.cov_c_n)]
        header += list(CURRENT_CSV_COLUMNS)
    values = np.hstack(blocks)
    out = io.StringIO()
    out.write(",".join(header) + "\n")
    body = np.char.mod("%.9g", values)
    for t, row in zip(estimate.t_ns.tolist(), body.tolist(), strict=True):
        out.write(f"{t}," + ",".join(row) + "\n")
    return out.getvalue()


def write_trajectory(out_dir: Path, estimate: Estimate) -> None:
    """Write ``trajectory.tum`` and ``trajectory.csv`` into an existing folder."""
    out_dir = Path(out_dir)
    try:
        write_tum(out_dir / TRAJECTORY_TUM, estimate.t_ns, estimate.p_n, estimate.q_nb_wxyz)
        write_text_atomic(out_dir / TRAJECTORY_CSV, format_trajectory_csv(estimate))
    except OSError as err:
        raise OutputError(f"cannot write the trajectory into {out_dir}: {err.strerror}") from err


def write_estimate_files(out_dir: Path, estimate: Estimate) -> None:
    """Write the estimator's further files (``estimate.files``) into an existing folder."""
    for name, text in estimate.files.items():
        try:
            write_text_atomic(Path(out_dir) / name, text)
        except OSError as err:
            raise OutputError(f"cannot write {name} into {out_dir}: {err.strerror}") from err


def write_summary(out_dir: Path, summary: Mapping[str, Any]) -> None:
    """Write ``summary.json`` (sorted keys, NaN written as null) into an existing folder."""
    text = json.dumps(_json_safe(summary), indent=2, sort_keys=True) + "\n"
    try:
        write_text_atomic(Path(out_dir) / SUMMARY_JSON, text)
    except OSError as err:
        raise OutputError(f"cannot write {SUMMARY_JSON} into {out_dir}: {err.strerror}") from err


def _json_safe(value: Any) -> Any:
    """Numbers, strings, lists and dicts for JSON: numpy scalars/arrays converted, NaN -> None."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def read_trajectory_csv(path: Path, *, estimator: str = "unknown") -> Estimate:
    """Read a ``trajectory.csv`` back (covariances become diagonal from the sigmas)."""
    path = Path(path)
    try:
        with path.open(encoding="utf-8", newline="") as handle:
            rows = list(csv.reader(handle))
    except OSError as err:
        raise HydronavError(f"cannot read trajectory {path}: {err.strerror}") from err
    if not rows or tuple(rows[0][: len(CSV_COLUMNS)]) != CSV_COLUMNS:
        raise HydronavError(
            f"{path}: not a hydronav trajectory.csv "
            "(the header must start with t_ns,p_n_north [m],...)"
        )
    header = rows[0]
    has_current = tuple(header[len(CSV_COLUMNS) :]) == CURRENT_CSV_COLUMNS
    try:
        t_ns = np.array([int(r[0]) for r in rows[1:]], dtype=np.int64)
        values = np.array([[float(v) for v in r[1:]] for r in rows[1:]], dtype=float)
    except (ValueError, IndexError) as err:
        raise HydronavError(f"{path}: a row is not numeric or is short") from err
    values = values.reshape(len(rows) - 1, len(header) - 1)

    def cov(col: int) -> FloatArray:
        sig = values[:, col : col + 3]
        diagonal: FloatArray = np.einsum("ni,ij->nij", sig**2, np.eye(3))
        return diagonal

    return Estimate(
        estimator=estimator,
        t_ns=t_ns,
        p_n=values[:, 0:3],
        q_nb_wxyz=values[:, 3:7],
        v_n=values[:, 7:10],
        v_b=values[:, 10:13],
        cov_p_n=cov(13),
        cov_v_n=cov(16),
        cov_theta_b=cov(19),
        c_n=values[:, 22:25] if has_current else None,
        cov_c_n=cov(25) if has_current else None,
    )
