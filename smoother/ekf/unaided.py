"""Honest position uncertainty of the kinematic filters where no velocity is fused.

The kinematic EKF of the paper carries no IMU bias states (paper mode) or
starts them from the turn-on sigmas (extended mode) but, without a DVL, its
horizontal position is dead reckoning on the IMU alone: its covariance then
grows with the filter's white process noise, far slower than the error does
(a consumer-grade IMU drifts kilometres in minutes). Over every interval
without a fused DVL report the horizontal position variance of the outputs is
raised by the free-inertial error growth of the configured IMU, from the
standard error budget of an unaided strapdown solution (per horizontal axis,
``t`` s since the last fused velocity):

    sigma^2(t) = (b_a t^2 / 2)^2            accelerometer turn-on bias b_a
               + (g b_g t^3 / 6)^2          tilt from the gyro turn-on bias b_g
               + q_a^2 t^3 / 3              velocity random walk (density q_a)
               + g^2 q_g^2 t^5 / 20         tilt random walk (density q_g)

The growth of each unaided interval stays in the variance after the interval
(the position error it caused is not observable from a later velocity), and
intervals are independent. Short intervals between two DVL reports add almost
nothing (``t^3``), so a DVL-aided run is unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import ImuSpec

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]
_NS_PER_S = 1e9


def free_inertial_variance(t_s: FloatArray, imu: ImuSpec, gravity: float) -> FloatArray:
    """Horizontal per-axis position error variance after ``t_s`` s of IMU-only dead
    reckoning, m^2 (the module doc's budget)."""
    t = np.asarray(t_s, dtype=np.float64)
    return np.asarray(
        (imu.accel_bias_sigma * t**2 / 2.0) ** 2
        + (gravity * imu.gyro_bias_sigma * t**3 / 6.0) ** 2
        + imu.accel_noise_density**2 * t**3 / 3.0
        + gravity**2 * imu.gyro_noise_density**2 * t**5 / 20.0
    )


def unaided_growth(
    t_ns: Int64Array, fixes_ns: Int64Array, imu: ImuSpec, gravity: float
) -> FloatArray:
    """The variance (m^2, per horizontal axis) to add at each output stamp ``t_ns``, given
    the stamps ``fixes_ns`` of the fused velocity reports (sorted); the first output
    stamp starts the first interval."""
    start = int(t_ns[0]) if t_ns.size else 0
    fixes = np.unique(np.concatenate([[start], fixes_ns[fixes_ns > start]]))
    k = np.searchsorted(fixes, t_ns, side="right") - 1
    since_s = (t_ns - fixes[k]) * (1.0 / _NS_PER_S)
    closed_s = np.diff(fixes) * (1.0 / _NS_PER_S)  # the interval ended by each later fix
    closed = np.concatenate([[0.0], np.cumsum(free_inertial_variance(closed_s, imu, gravity))])
    return np.asarray(closed[k] + free_inertial_variance(since_s, imu, gravity))


def with_unaided_growth(
    t_ns: Int64Array, cov_p_n: FloatArray, fixes_ns: Int64Array, imu: ImuSpec, gravity: float
) -> FloatArray:
    """``cov_p_n`` (N, 3, 3) with :func:`unaided_growth` added to the north and east
    variances."""
    grown = cov_p_n.copy()
    growth = unaided_growth(t_ns, fixes_ns, imu, gravity)
    grown[:, 0, 0] += growth
    grown[:, 1, 1] += growth
    return grown
