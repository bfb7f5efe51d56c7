"""Is the gyro in the configured unit? Its integrated rotation against an independent one.

Two references tell how far the sensor turned over short windows (``WINDOW_S``):

- the IMU message's own orientation (when the driver fills it in,
  ``orientation_covariance[0] != -1``): the angle of ``q_a^-1 q_b``;
- the magnetometer: the angle between the field vectors ``m_a`` and ``m_b``
  (a field fixed in the world, seen from a rotating sensor).

The gyro predicts each of them from ``phi = sum(omega dt)`` over the window
(rad, IMU frame): ``|s phi|`` for the orientation, the angle between ``m_a``
and ``exp(S(s phi))^T m_a`` for the field, for every unit ``[topics.imu]
gyro_unit`` accepts (``s`` = that unit's factor over the configured one). The
unit whose prediction has the smallest median error explains the data; when it
is not the configured one by a clear margin the mission fails with the fix
(a gyro in deg/s read as rad/s turns a 0.9 m/s vehicle into an 88 m/s one).
Only angles are compared, so neither axis conventions nor mountings matter.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.bag.adapters.base import Conversion
from smoother.bag.findings import Check, ConfigFix, Decision, Finding, Findings
from smoother.config.model import TopicSpec
from smoother.config.topics import IMU_UNIT_KEYS, IMU_UNITS, imu_unit
from smoother.config.units import unit_factor
from smoother.roles import Role
from smoother.rotations import so3_exp
from smoother.streams import ImuSamples, MagSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Length of a comparison window, s.
WINDOW_S = 0.5
#: A window counts when the reference turned at least this much, rad (0.6 deg).
MIN_ROTATION_RAD = 0.01
#: Windows needed before a verdict.
MIN_WINDOWS = 5
#: The better unit must explain the data this much better than the configured one.
MARGIN = 3.0


@dataclass(frozen=True)
class UnitFit:
    """How well each gyro unit explains the reference: median angle error (rad) per unit,
    over ``windows`` windows in which the reference turned."""

    errors: dict[str, float]
    windows: int

    def best(self) -> str:
        """The unit with the smallest error."""
        return min(self.errors, key=lambda u: self.errors[u])


def _integrated(t_ns: Int64Array, omega: FloatArray) -> FloatArray:
    """Cumulative ``sum(omega dt)`` at the IMU stamps (rad), rate held over each interval."""
    dt = np.diff(t_ns).astype(np.float64) * 1e-9
    steps = omega[:-1] * dt[:, None]
    return np.vstack([np.zeros((1, 3)), np.cumsum(steps, axis=0)])


def _windows(t_ns: Int64Array) -> tuple[Int64Array, Int64Array]:
    """Start and end indices of the windows over sorted reference stamps ``t_ns``."""
    if t_ns.shape[0] < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    ends = np.searchsorted(t_ns, t_ns + round(WINDOW_S * 1e9))
    starts = np.arange(t_ns.shape[0])
    ok = ends < t_ns.shape[0]
    step = max(1, int(np.sum(t_ns < t_ns[0] + round(WINDOW_S * 1e9))) // 2)
    starts, ends = starts[ok][::step], ends[ok][::step]
    return starts.astype(np.int64), ends.astype(np.int64)


def _rotation_vectors(
    imu_t_ns: Int64Array, omega: FloatArray, a_ns: Int64Array, b_ns: Int64Array
) -> FloatArray:
    """``phi`` between stamps ``a`` and ``b`` from the gyro (configured unit, rad)."""
    cumulative = _integrated(imu_t_ns, omega)
    t = imu_t_ns.astype(np.float64)

    def at(stamps: Int64Array) -> FloatArray:
        s = stamps.astype(np.float64)
        return np.stack([np.interp(s, t, cumulative[:, i]) for i in range(3)], axis=1)

    return at(b_ns) - at(a_ns)


def _angle_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """Angles between rows of ``a`` and ``b``, rad."""
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    return np.asarray(np.arctan2(cross, np.sum(a * b, axis=1)), dtype=np.float64)


def _scales(configured: str) -> dict[str, float]:
    """Factor turning the configured gyro stream into each candidate unit's reading."""
    quantity = IMU_UNIT_KEYS["gyro_unit"]
    base = unit_factor(quantity, configured) or 1.0
    return {u: (unit_factor(quantity, u) or 1.0) / base for u in IMU_UNITS["gyro_unit"]}


def fit_against_orientation(
    t_ns: Int64Array, omega: FloatArray, q_xyzw: FloatArray, configured: str
) -> UnitFit | None:
    """Gyro units against the message orientation ``q_xyzw`` at the IMU stamps (sorted)."""
    good = np.isfinite(q_xyzw).all(axis=1) & (np.linalg.norm(q_xyzw, axis=1) > 0.5)
    t_ns, omega, q = t_ns[good], omega[good], q_xyzw[good]
    if t_ns.shape[0] < 2:
        return None
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    a, b = _windows(t_ns)
    # angle of q_a^-1 q_b: 2 acos(|<q_a, q_b>|)
    dot = np.clip(np.abs(np.sum(q[a] * q[b], axis=1)), 0.0, 1.0)
    observed = 2.0 * np.arccos(dot)
    phi = _rotation_vectors(t_ns, omega, t_ns[a], t_ns[b])

    def predicted(scale: float) -> FloatArray:
        angle = np.linalg.norm(phi * scale, axis=1)
        return np.asarray(np.abs(np.mod(angle + np.pi, 2.0 * np.pi) - np.pi), dtype=np.float64)

    return _fit(observed, predicted, configured)


def fit_against_field(
    imu_t_ns: Int64Array,
    omega_b: FloatArray,
    mag_t_ns: Int64Array,
    m_b: FloatArray,
    configured: str,
) -> UnitFit | None:
    """Gyro units against the rotation of the magnetic field (both in body axes, sorted)."""
    inside = (mag_t_ns >= imu_t_ns[0]) & (mag_t_ns <= imu_t_ns[-1]) if imu_t_ns.size else None
    if inside is None or np.count_nonzero(inside) < 2:
        return None
    mag_t_ns, m_b = mag_t_ns[inside], m_b[inside]
    a, b = _windows(mag_t_ns)
    observed = _angle_between(m_b[a], m_b[b])
    phi = _rotation_vectors(imu_t_ns, omega_b, mag_t_ns[a], mag_t_ns[b])

    def predicted(scale: float) -> FloatArray:
        rotated = np.array(
            [so3_exp(p * scale).T @ m for p, m in zip(phi, m_b[a], strict=True)]
        ).reshape(-1, 3)
        return _angle_between(m_b[a], rotated)

    return _fit(observed, predicted, configured)


def _fit(
    observed: FloatArray, predicted_of: Callable[[float], FloatArray], configured: str
) -> UnitFit | None:
    """Median errors of every candidate unit over the windows that turned."""
    turned = observed > MIN_ROTATION_RAD
    if np.count_nonzero(turned) < MIN_WINDOWS:
        return None
    errors: dict[str, float] = {}
    for unit, scale in _scales(configured).items():
        predicted = predicted_of(scale)[turned]
        errors[unit] = float(np.median(np.abs(predicted - observed[turned])))
    return UnitFit(errors=errors, windows=int(np.count_nonzero(turned)))


def report_gyro_unit(
    fit: UnitFit | None, configured: str, findings: Findings, *, topic: str, reference: str
) -> None:
    """A failing finding with the fix when another unit explains ``reference`` clearly better."""
    if fit is None:
        return
    best = fit.best()
    if best == configured or fit.errors[best] * MARGIN > fit.errors[configured]:
        return
    findings.add(
        Check.GYRO_UNIT,
        Decision.FAIL,
        f"topic {topic}: the gyro read as {configured} does not turn as {reference} does "
        f"(median error {np.rad2deg(fit.errors[configured]):.2g} deg per {WINDOW_S:g} s, "
        f"{np.rad2deg(fit.errors[best]):.2g} deg read as {best}; {fit.windows} windows): set "
        f'gyro_unit = "{best}" in [topics.imu]',
        role=Role.IMU.value,
        topic=topic,
        count=fit.windows,
        fix=ConfigFix("topics.imu", "gyro_unit", best),
    )


def check_gyro_against_field(
    streams: Mapping[str, object], topics: Mapping[str, TopicSpec], conversion: Conversion
) -> tuple[Finding, ...]:
    """The gyro against the rotation of the magnetometer field (validated streams by role)."""
    imu, mag = streams.get(Role.IMU.value), streams.get(Role.MAGNETOMETER.value)
    spec = topics.get(Role.IMU.value)
    if not isinstance(imu, ImuSamples) or not isinstance(mag, MagSamples) or spec is None:
        return ()
    if len(imu) < 2 or len(mag) < 2:
        return ()
    configured = imu_unit(spec, "gyro_unit")
    fit = fit_against_field(
        imu.t_ns,
        imu.omega_imu @ conversion.R_b_imu.T,
        mag.t_ns,
        mag.m_mag @ conversion.R_b_mag.T,
        configured,
    )
    findings = Findings()
    report_gyro_unit(
        fit, configured, findings, topic=spec.topic, reference="the magnetometer field"
    )
    return tuple(findings.items)
