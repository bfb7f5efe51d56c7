"""One mission's data for identification: the smoothed state on a grid of IMU stamps.

The smoother (with the DVL) gives, at its keyframes, the velocity over ground ``v_b``
(m/s, body FRD), the attitude ``q_nb_wxyz`` and the water current ``c_n`` (m/s, NED).
:func:`mission_series` brings them to the IMU stamps (every k-th, at most
``GRID_RATE_HZ``): velocity and current linearly, the attitude through the gyro: from
keyframe ``k`` on, ``q(t) = q_k Exp(phi(t)) Exp(alpha rho)`` with ``phi`` the integrated
body rate since ``t_k`` and ``rho`` the small rotation left at ``t_{k+1}``, spread linearly
(``alpha`` from 0 to 1) so that ``q`` meets ``q_{k+1}``. (The roll and pitch oscillations of
an ROV last about a second: a linear interpolation of keyframes a quarter of a second apart
would flatten them.) The velocity likewise through the accelerometer: from keyframe ``k``
on, ``v_n(t) = v_n,k + int_{t_k}^t a_n dt + alpha (v_n,k+1 - v_n,k - int_{t_k}^{t_k+1} a_n
dt)`` with the inertial acceleration of the body origin

    a_n = R_nb (R_b_imu (f_imu - b_a) - omega x (omega x t_b_imu) - omega_dot x t_b_imu)
          + g_n

(eq. 32 solved for ``a_b``; ``b_a`` the smoother's final accelerometer bias, ``omega_dot``
the gyro's central difference) and ``v_b = R_bn v_n``: the spread takes out what a constant
accelerometer error leaves. (Measured on the simulator's identification missions, seeds
1-3: a linear interpolation of the keyframes a quarter of a second apart is 2-5 mm/s RMS
off the true horizontal velocity between them, as much as the smoother's own error at the
keyframes, and not random: it made the identified roll inertia 0.7-2.1 of its sigmas high
on all three; carried, 0.2-0.5 mm/s.) Also

- the body rates ``omega_b = R_b_imu (omega_imu - b_g)`` of the gyro with the smoother's
  final gyro bias ``b_g`` removed (rad/s), lightly averaged over ``RATE_WINDOW`` samples;
- the thruster inputs as recorded (input units, config order; each held until the next),
  from the last one before the first stamp on;
- the smoother's uncertainty of its DVL calibration (scale factor, boresight angles in the
  DVL frame, from ``calibration.json``; the sensor's priors where the file has none): the
  smoothed velocity carries those errors, so the fit estimates them again as nuisances;
- the mean 1-sigma of the smoothed roll and pitch (rad): a tilt error of the attitude reads
  as a restoring moment, so the fit carries it as a nuisance too;
- the smoothed velocity's 1-sigma in body axes (m/s) and the roll and pitch 1-sigma (rad),
  for the share of the parameters' uncertainty that the data's own errors carry;
- the identification windows: runs of consecutive keyframes, each at least ``window_s``
  long, whose every keyframe sits on a valid DVL report (where the smoothed velocity is
  measured, not predicted by the configured model). A window is a pair of indices
  into the IMU grid.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.calibration import CALIBRATION_JSON
from smoother.config.model import Config
from smoother.errors import EstimationError
from smoother.estimate import Estimate
from smoother.quaternions import multiply, normalize, to_rotation_matrices
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Samples of the gyro averaged around each stamp (a centred moving average).
RATE_WINDOW = 5
#: The grid's highest rate, Hz: every k-th IMU stamp with k the IMU rate over this, rounded
#: (the thruster inputs and the dynamics are slower; the gyro is averaged first).
GRID_RATE_HZ = 50.0
#: A keyframe is measured when a valid DVL report lies within this of it, ns.
DVL_MATCH_NS = 20_000_000
#: The DVL calibration's sigmas when the smoother wrote none (its own priors).
DVL_SCALE_PRIOR_SIGMA = 0.003
DVL_BORESIGHT_PRIOR_SIGMA_DEG = 2.0
#: The smoother's file with the final IMU biases and the DVL calibration.


@dataclass(frozen=True)
class MissionSeries:
    """One mission on the IMU grid (module docstring); every array has N rows.

    ``windows`` (W, 2): start and end index of each identification window.
    ``input_t_ns`` (K,) and ``inputs`` (K, n): the thruster inputs, the first at or before
    ``t_ns[0]``.
    ``dvl_scale_sigma`` (dimensionless) and ``dvl_boresight_sigma`` (3,) rad: the 1-sigma of
    the smoother's DVL scale factor and boresight angles; ``R_b_dvl`` the DVL mounting;
    ``tilt_sigma`` (2,) rad: the mean 1-sigma of the smoothed roll and pitch;
    ``sigma_v_b`` (N, 3) m/s: the 1-sigma of ``v_b`` per body axis; ``sigma_tilt`` (N, 2)
    rad: of the roll and pitch.
    """

    source: str
    t_ns: Int64Array
    v_b: FloatArray
    omega_b: FloatArray
    q_nb_wxyz: FloatArray
    c_n: FloatArray
    input_t_ns: Int64Array
    inputs: FloatArray
    windows: Int64Array
    dvl_scale_sigma: float
    dvl_boresight_sigma: FloatArray
    R_b_dvl: FloatArray
    tilt_sigma: FloatArray
    sigma_v_b: FloatArray
    sigma_tilt: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def t_s(self) -> FloatArray:
        """Seconds from the first stamp."""
        result: FloatArray = (self.t_ns - self.t_ns[0]).astype(np.float64) * 1e-9
        return result

    @property
    def measured_duration_s(self) -> float:
        """Total length of the identification windows, s."""
        t = self.t_s
        return float(np.sum(t[self.windows[:, 1]] - t[self.windows[:, 0]]))


def mission_series(
    data: SensorData, config: Config, estimate: Estimate, *, window_s: float
) -> MissionSeries:
    """The smoothed mission of ``estimate`` on the IMU grid of ``data`` (module docstring).

    ``estimate`` is the smoother's, at its keyframes (no output decimation), with its
    current. An :class:`~smoother.errors.EstimationError` says what is missing: thruster
    inputs, DVL reports, a current, or any window of ``window_s`` with the DVL.
    """
    where = data.source
    if data.thrusters is None or len(data.thrusters) < 2:
        raise EstimationError(
            f"{where}: no thruster inputs: identification needs the [topics.thrusters] stream"
        )
    if data.dvl is None or not np.any(data.dvl.valid):
        raise EstimationError(
            f"{where}: no valid DVL report: identification needs a mission with the DVL"
        )
    if estimate.c_n is None:
        raise EstimationError(f"{where}: the estimate has no water current: use the smoother")
    inside = np.flatnonzero(
        (data.imu.t_ns >= estimate.t_ns[0]) & (data.imu.t_ns <= estimate.t_ns[-1])
    )
    every = max(1, round(config.sensors.imu.rate_hz / GRID_RATE_HZ))
    t_key = estimate.t_ns.astype(np.float64)

    def interpolate(values: FloatArray) -> FloatArray:
        return np.column_stack([np.interp(t, t_key, values[:, j]) for j in range(values.shape[1])])

    calibration = _calibration(estimate)
    biases = calibration.get("imu_bias_final", {})
    mounting = config.sensors.imu.mounting
    omega_imu = data.imu.omega_imu[inside] - np.asarray(biases.get("gyroscope_rad_s", np.zeros(3)))
    f_imu = data.imu.f_imu[inside] - np.asarray(biases.get("accelerometer_m_s2", np.zeros(3)))
    omega_b = _moving_average(omega_imu @ mounting.R_b_s.T, RATE_WINDOW)[::every]
    f_b = _moving_average(f_imu @ mounting.R_b_s.T, RATE_WINDOW)[::every]
    t_ns = data.imu.t_ns[inside[::every]]
    t = t_ns.astype(np.float64)
    if t_ns.shape[0] < 2:
        raise EstimationError(f"{where}: fewer than two IMU samples inside the smoothed span")
    first_input = max(0, int(np.searchsorted(data.thrusters.t_ns, t_ns[0], side="right")) - 1)
    measured = _measured_keyframes(estimate.t_ns, data.dvl.t_ns[data.dvl.valid])
    windows = _windows(estimate.t_ns, measured, t_ns, window_s)
    if windows.shape[0] == 0:
        raise EstimationError(
            f"{where}: no stretch of {window_s:g} s with DVL reports at every keyframe: "
            "identification needs the DVL"
        )
    q_nb_wxyz = _attitude(t, t_key, estimate.q_nb_wxyz, omega_b)
    R_nb = to_rotation_matrices(q_nb_wxyz)
    a_b = _body_acceleration(t, f_b, omega_b, mounting.t_b_s)
    a_n = np.einsum("nij,nj->ni", R_nb, a_b) + np.array([0.0, 0.0, config.vehicle.gravity])
    v_n = _carried(t, t_key, estimate.v_n, _cumulative(t, a_n))
    return MissionSeries(
        source=where,
        t_ns=t_ns,
        v_b=np.einsum("nji,nj->ni", R_nb, v_n),
        omega_b=omega_b,
        q_nb_wxyz=q_nb_wxyz,
        c_n=interpolate(estimate.c_n),
        input_t_ns=data.thrusters.t_ns[first_input:],
        inputs=data.thrusters.u[first_input:],
        windows=windows,
        dvl_scale_sigma=float(
            calibration.get("dvl_scale_factor", {}).get("sigma") or DVL_SCALE_PRIOR_SIGMA
        ),
        dvl_boresight_sigma=np.deg2rad(
            calibration.get("dvl_boresight", {}).get("sigma_deg")
            or [DVL_BORESIGHT_PRIOR_SIGMA_DEG] * 3
        ),
        R_b_dvl=np.eye(3) if config.sensors.dvl is None else config.sensors.dvl.mounting.R_b_s,
        tilt_sigma=np.mean(estimate.sigma_theta_b[:, :2], axis=0),
        sigma_v_b=interpolate(_body_sigma(estimate)),
        sigma_tilt=interpolate(estimate.sigma_theta_b[:, :2]),
    )


def _body_sigma(estimate: Estimate) -> FloatArray:
    """1-sigma of ``v_b`` per body axis (K, 3): ``sqrt(diag(R_bn cov_v_n R_nb))``."""
    R_nb = to_rotation_matrices(estimate.q_nb_wxyz)
    cov_b = np.einsum("nji,njk,nkl->nil", R_nb, estimate.cov_v_n, R_nb)
    result: FloatArray = np.sqrt(np.maximum(np.einsum("nii->ni", cov_b), 0.0))
    return result


def _calibration(estimate: Estimate) -> dict[str, Any]:
    """The smoother's ``calibration.json`` (empty when it wrote none)."""
    text = estimate.files.get(CALIBRATION_JSON)
    content = {} if text is None else json.loads(text)
    return content if isinstance(content, dict) else {}


def _moving_average(values: FloatArray, width: int) -> FloatArray:
    """Centred moving average over ``width`` rows (shorter at the ends)."""
    kernel = np.ones(width)
    counts = np.convolve(np.ones(values.shape[0]), kernel, mode="same")
    averaged = [np.convolve(values[:, j], kernel, mode="same") / counts for j in range(3)]
    return np.column_stack(averaged)


def _cumulative(t: FloatArray, rate: FloatArray) -> FloatArray:
    """``int_{t_0}^t rate dt`` (N, 3) by the trapezoid rule; ``t`` in ns."""
    steps = 0.5 * (rate[1:] + rate[:-1]) * np.diff(t)[:, None] * 1e-9
    result: FloatArray = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    return result


def _body_acceleration(
    t: FloatArray, f_b: FloatArray, omega_b: FloatArray, t_b_imu: FloatArray
) -> FloatArray:
    """``a_b - R_bn g_n`` (N, 3), m/s^2: the specific force at the body origin,
    ``f_b - omega x (omega x t_b_imu) - omega_dot x t_b_imu`` (module docstring)."""
    omega_dot = np.gradient(omega_b, t * 1e-9, axis=0)
    lever = np.broadcast_to(np.asarray(t_b_imu, dtype=float), omega_b.shape)
    result: FloatArray = (
        f_b - np.cross(omega_b, np.cross(omega_b, lever)) - np.cross(omega_dot, lever)
    )
    return result


def _carried(t: FloatArray, t_key: FloatArray, key: FloatArray, integral: FloatArray) -> FloatArray:
    """The keyframe values ``key`` (K, 3) carried between keyframes by the rate whose
    running integral on ``t`` is ``integral`` (N, 3), the mismatch at the next keyframe
    spread linearly (module docstring)."""
    at_key = np.column_stack([np.interp(t_key, t, integral[:, j]) for j in range(3)])
    k = np.clip(np.searchsorted(t_key, t, side="right") - 1, 0, t_key.shape[0] - 2)
    rest = key[k + 1] - key[k] - (at_key[k + 1] - at_key[k])
    alpha = np.clip((t - t_key[k]) / (t_key[k + 1] - t_key[k]), 0.0, 1.0)
    result: FloatArray = key[k] + integral - at_key[k] + alpha[:, None] * rest
    return result


def _attitude(
    t: FloatArray, t_key: FloatArray, q_key: FloatArray, omega_b: FloatArray
) -> FloatArray:
    """The keyframe attitudes carried between keyframes by the gyro (module docstring)."""
    phi = _cumulative(t, omega_b)  # integrated rate since t[0]
    at_key = np.column_stack([np.interp(t_key, t, phi[:, j]) for j in range(3)])
    k = np.clip(np.searchsorted(t_key, t, side="right") - 1, 0, t_key.shape[0] - 2)
    forward = multiply(q_key[k], _exp(phi - at_key[k]))
    reached = multiply(q_key[k], _exp(at_key[k + 1] - at_key[k]))
    rest = _log(multiply(_conjugate(reached), q_key[k + 1]))
    alpha = np.clip((t - t_key[k]) / (t_key[k + 1] - t_key[k]), 0.0, 1.0)
    return normalize(multiply(forward, _exp(alpha[:, None] * rest)))


def _exp(phi: FloatArray) -> FloatArray:
    """Unit quaternions (N, 4) of rotation vectors (N, 3), rad."""
    angle = np.linalg.norm(phi, axis=1)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5)
    return np.column_stack([np.cos(half), phi * scale[:, None]])


def _log(q: FloatArray) -> FloatArray:
    """Rotation vectors (N, 3) of unit quaternions (N, 4), shortest arc."""
    q = np.where((q[:, 0] < 0.0)[:, None], -q, q)
    vector = q[:, 1:]
    sine = np.linalg.norm(vector, axis=1)
    angle = 2.0 * np.arctan2(sine, q[:, 0])
    scale = np.where(sine > 1e-12, angle / np.maximum(sine, 1e-300), 2.0)
    result: FloatArray = vector * scale[:, None]
    return result


def _conjugate(q: FloatArray) -> FloatArray:
    result: FloatArray = q * np.array([1.0, -1.0, -1.0, -1.0])
    return result


def _measured_keyframes(t_key: Int64Array, t_dvl: Int64Array) -> NDArray[np.bool_]:
    """Which keyframes sit within :data:`DVL_MATCH_NS` of a valid DVL report."""
    right = np.clip(np.searchsorted(t_dvl, t_key), 1, t_dvl.shape[0] - 1)
    nearest = np.minimum(np.abs(t_dvl[right] - t_key), np.abs(t_key - t_dvl[right - 1]))
    result: NDArray[np.bool_] = nearest <= DVL_MATCH_NS
    return result


def _windows(
    t_key: Int64Array, measured: NDArray[np.bool_], t_grid: Int64Array, window_s: float
) -> Int64Array:
    """Consecutive runs of measured keyframes cut into windows of at least ``window_s``,
    as index pairs into ``t_grid`` (the nearest grid stamp of each end keyframe)."""
    window_ns = round(window_s * 1e9)
    windows: list[tuple[int, int]] = []
    start: int | None = None
    for k in range(t_key.shape[0]):
        if not measured[k]:
            start = None
            continue
        if start is None:
            start = k
        elif t_key[k] - t_key[start] >= window_ns:
            windows.append((start, k))
            start = k
    if not windows:
        return np.zeros((0, 2), dtype=np.int64)
    ends = t_key[np.array(windows)]
    index = np.clip(np.searchsorted(t_grid, ends), 0, t_grid.shape[0] - 1)
    left = np.clip(index - 1, 0, None)
    closer = np.abs(t_grid[left] - ends) < np.abs(t_grid[index] - ends)
    result: Int64Array = np.where(closer, left, index).astype(np.int64)
    return result
