"""Sensor measurements brought to the keyframe instants (vectorised over the mission).

IMU samples (:func:`prepare_imu`) are taken as instantaneous values at their
stamps, so each one holds over the period *centred* on its stamp (from the
midpoint with the previous stamp to the midpoint with the next), which makes
the zero-order-hold preintegration of :mod:`factors.imu` a midpoint rule
(second order) instead of a rectangle rule delayed by half a period; the
preintegration rotates each sample's specific force to its stamp
(``sample_t_ns``), since GTSAM applies the attitude at the start of the hold
(half a period early: while pitching, gravity's reaction tilted by half a
period's turn read as a horizontal acceleration and biased the DVL scale). The
accelerometer measures the acceleration of the IMU point, which includes the
Euler term ``omega_dot_b x t_b_imu`` (paper eq. 32 leaves it in the noise;
GTSAM's ``body_P_sensor`` removes only the centripetal term). It is removed
from the specific force with ``omega_dot`` from a centred difference of the
gyro over ``+-window/2``::

    f_imu' = f_imu - R_imu_b (omega_dot_b x t_b_imu)

Summed over an interval the differences telescope, so the velocity change it
removes is the difference of the (window-averaged) rates at the interval ends
times the lever arm, i.e. the velocity difference between the IMU point and
the body origin; without it the IMU factors contradict the DVL by up to
``|omega| |t_b_imu|`` per keyframe, several IMU sigmas of a MEMS unit.

How each sensor's time offset from the keyframes is handled:

- **DVL**: keyframes sit at the usable DVL reports, so a report is fused at
  its own stamp; the gyro interpolated linearly to that stamp gives the
  lever-arm rate.
- **Magnetometer**: the samples within ``window / 2`` of a keyframe are
  *predicted to the keyframe through the gyro*: with the body rotation vector
  ``phi_b = R_b_imu (G(t_k) - G(t_s))``, where ``G`` is the integral of the
  (centred-hold) raw gyro, the body-frame field at the keyframe is
  ``m_b(t_k) = Exp(-phi_b) m_b(t_s)`` (``R_nb(t_k) = R_nb(t_s) Exp(phi_b)``).
  They are averaged, so the heading of keyframe ``k`` uses ``n_k`` samples.
  The gyro bias is left in ``phi`` (it moves the field by at most
  ``b_g window / 2``, about 1e-4 rad for an MTi-class gyro).
- **Depth**: linearly interpolated to the keyframe between the two depth
  samples around it (vertical speed is slow and nearly constant over 0.1 s);
  a keyframe with no sample on one side within ``max_gap`` gets none.
- **Thruster inputs**: held between samples (zero-order hold); the body-axis
  thrust of each input sample is ``X = T_b[0] F(u)``, ``Y = T_b[1] F(u)``
  (eqs. 20-23; :meth:`smoother.thrusters.ThrusterBank.static_forces`). The
  model factors integrate the thrust averaged over sub-steps of at most
  ``model_step_s`` (the impulse is kept exactly; :class:`HeldSignal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Mounting
from smoother.streams import DepthSamples, ImuSamples, MagSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

_S_PER_NS = 1e-9


@dataclass(frozen=True)
class ImuSeries:
    """IMU samples prepared for preintegration (module docstring).

    ``t_ns``: the stamps; ``hold_t_ns``: when each sample starts to hold (the
    midpoint with the previous stamp; the first one half a period early);
    ``f_imu`` (N, 3): specific force without the Euler term, m/s^2;
    ``omega_imu`` (N, 3): gyro, rad/s; both in the IMU frame.
    """

    t_ns: Int64Array
    hold_t_ns: Int64Array
    f_imu: FloatArray
    omega_imu: FloatArray


def prepare_imu(imu: ImuSamples, mounting: Mounting, window_s: float) -> ImuSeries:
    """Centred hold times and the Euler-term correction (module docstring)."""
    t = imu.t_ns
    hold = np.empty_like(t)
    hold[1:] = t[:-1] + (t[1:] - t[:-1]) // 2
    hold[0] = t[0] - (t[1] - t[0]) // 2
    median_period_ns = float(np.median(np.diff(t)))
    half = max(1, round(0.5 * window_s * 1e9 / median_period_ns))
    R_b_imu = np.asarray(mounting.R_b_s, dtype=float)
    omega_b = np.asarray(imu.omega_imu, dtype=float) @ R_b_imu.T
    rows = np.arange(len(t))
    ahead = np.minimum(rows + half, len(t) - 1)
    behind = np.maximum(rows - half, 0)
    span_s = (t[ahead] - t[behind]).astype(np.float64) * _S_PER_NS
    omega_dot_b = (omega_b[ahead] - omega_b[behind]) / span_s[:, None]
    euler_b = np.cross(omega_dot_b, np.asarray(mounting.t_b_s, dtype=float))
    f_imu = np.asarray(imu.f_imu, dtype=float) - euler_b @ R_b_imu
    return ImuSeries(t_ns=t, hold_t_ns=hold, f_imu=f_imu, omega_imu=np.asarray(imu.omega_imu))


class HeldSignal:
    """A sample-and-hold signal: sample ``k`` holds from ``hold_t_ns[k]`` until the next.

    Gives its integral from the first hold time (``integral``) and its mean
    over consecutive intervals (``mean``); the last sample holds on.
    """

    def __init__(self, hold_t_ns: Int64Array, values: FloatArray) -> None:
        self._hold = np.asarray(hold_t_ns, dtype=np.int64)
        self._values = np.asarray(values, dtype=float)
        dt_s = np.diff(self._hold).astype(np.float64) * _S_PER_NS
        self._cumulative = np.zeros_like(self._values)
        np.cumsum(self._values[:-1] * dt_s[:, None], axis=0, out=self._cumulative[1:])

    def integral(self, t_ns: Int64Array) -> FloatArray:
        """The integral up to each stamp (N,), (N, d) in value-seconds."""
        query = np.asarray(t_ns, dtype=np.int64)
        row = np.clip(np.searchsorted(self._hold, query, side="right") - 1, 0, None)
        since_s = (query - self._hold[row]).astype(np.float64) * _S_PER_NS
        result: FloatArray = self._cumulative[row] + self._values[row] * since_s[:, None]
        return result

    def mean(self, edges_ns: Int64Array) -> FloatArray:
        """The mean over each interval between consecutive ``edges_ns``, (N - 1, d)."""
        durations_s = np.diff(np.asarray(edges_ns, dtype=np.int64)).astype(np.float64) * _S_PER_NS
        result: FloatArray = np.diff(self.integral(edges_ns), axis=0) / durations_s[:, None]
        return result


def gyro_at(imu: ImuSeries, t_ns: Int64Array) -> FloatArray:
    """The gyro (IMU frame, rad/s) linearly interpolated to each stamp, (N, 3)."""
    stamps, omega = imu.t_ns, np.asarray(imu.omega_imu, dtype=float)
    query = np.asarray(t_ns, dtype=np.int64)
    right = np.clip(np.searchsorted(stamps, query, side="right"), 1, len(stamps) - 1)
    left = right - 1
    span = (stamps[right] - stamps[left]).astype(np.float64)
    frac = np.clip((query - stamps[left]).astype(np.float64) / span, 0.0, 1.0)
    result: FloatArray = omega[left] + frac[:, None] * (omega[right] - omega[left])
    return result


def _exp_rotate(phi: FloatArray, vectors: FloatArray) -> FloatArray:
    """``Exp(phi_k) v_k`` row by row (Rodrigues), (N, 3)."""
    angle = np.linalg.norm(phi, axis=1)
    small = angle < 1e-9
    safe = np.where(small, 1.0, angle)
    axis = phi / safe[:, None]
    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
    cross = np.cross(axis, vectors)
    dot = np.einsum("ij,ij->i", axis, vectors)[:, None]
    rotated = vectors * cos + cross * sin + axis * dot * (1.0 - cos)
    first_order = vectors + np.cross(phi, vectors)
    result: FloatArray = np.where(small[:, None], first_order, rotated)
    return result


def nearest_keyframes(
    keyframes_ns: Int64Array, t_ns: Int64Array, window_s: float
) -> tuple[Int64Array, NDArray[np.bool_]]:
    """The keyframe nearest to each sample at ``t_ns`` and whether it lies within
    ``window_s / 2`` of it (the samples a keyframe averages)."""
    half_ns = round(0.5 * window_s / _S_PER_NS)
    nearest = np.searchsorted(keyframes_ns, t_ns)
    before = np.clip(nearest - 1, 0, len(keyframes_ns) - 1)
    after = np.clip(nearest, 0, len(keyframes_ns) - 1)
    pick_after = np.abs(keyframes_ns[after] - t_ns) < np.abs(t_ns - keyframes_ns[before])
    owner = np.where(pick_after, after, before)
    return owner, np.abs(keyframes_ns[owner] - t_ns) <= half_ns


@dataclass(frozen=True)
class KeyframeHeadings:
    """Body-frame magnetic field at each keyframe and how many samples it averages.

    ``field_b`` (K, 3) in the magnetometer's unit (tesla), NaN where
    ``count == 0``.
    """

    field_b: FloatArray
    count: Int64Array


def keyframe_headings(
    keyframes_ns: Int64Array,
    mag: MagSamples,
    *,
    field_mag: FloatArray,
    R_b_mag: FloatArray,
    R_b_imu: FloatArray,
    gyro: HeldSignal,
    window_s: float,
) -> KeyframeHeadings:
    """Average the (iron-corrected) ``field_mag`` samples near each keyframe (module docstring)."""
    owner, near = nearest_keyframes(keyframes_ns, mag.t_ns, window_s)
    owner, samples_t = owner[near], mag.t_ns[near]
    field_b = np.asarray(field_mag, dtype=float)[near] @ np.asarray(R_b_mag, dtype=float).T
    phi_b = (gyro.integral(keyframes_ns[owner]) - gyro.integral(samples_t)) @ np.asarray(R_b_imu).T
    at_keyframe = _exp_rotate(-phi_b, field_b)
    sums = np.zeros((len(keyframes_ns), 3))
    np.add.at(sums, owner, at_keyframe)
    count = np.bincount(owner, minlength=len(keyframes_ns)).astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count[:, None] > 0, sums / np.maximum(count, 1)[:, None], np.nan)
    return KeyframeHeadings(field_b=mean, count=count)


def keyframe_depths(keyframes_ns: Int64Array, depth: DepthSamples, max_gap_s: float) -> FloatArray:
    """Sensor depth (m) at each keyframe by linear interpolation; NaN without support.

    A keyframe gets a depth when a sample lies at most ``max_gap_s`` before it
    and another at most ``max_gap_s`` after it (or one sits exactly on it).
    """
    t_depth = depth.t_ns
    max_gap_ns = round(max_gap_s / _S_PER_NS)
    right = np.searchsorted(t_depth, keyframes_ns, side="left")
    right_c = np.clip(right, 0, len(t_depth) - 1)
    left_c = np.clip(right - 1, 0, len(t_depth) - 1)
    exact = t_depth[right_c] == keyframes_ns
    supported = (
        (right > 0)
        & (right < len(t_depth))
        & (keyframes_ns - t_depth[left_c] <= max_gap_ns)
        & (t_depth[right_c] - keyframes_ns <= max_gap_ns)
    ) | exact
    reference = t_depth[0]
    values = np.interp(
        (keyframes_ns - reference).astype(np.float64),
        (t_depth - reference).astype(np.float64),
        np.asarray(depth.depth, dtype=float),
    )
    result: FloatArray = np.where(supported, values, np.nan)
    return result
