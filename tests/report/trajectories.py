"""Hand-made trajectories with known answers, shared by the evaluation and report tests."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.evaluation.reference import TimedReference

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

T0_NS = 1_700_000_000 * 1_000_000_000


def stamps(duration_s: float, rate_hz: float, start_s: float = 0.0) -> Int64Array:
    """Stamps (ns) from ``start_s`` to ``start_s + duration_s`` inclusive at ``rate_hz``."""
    n = round(duration_s * rate_hz) + 1
    return T0_NS + np.round((start_s + np.arange(n) / rate_hz) * 1e9).astype(np.int64)


def yaw_quaternions(yaw_rad: FloatArray) -> FloatArray:
    """``q_nb_wxyz`` of pure headings (rotation about NED down)."""
    half = 0.5 * np.asarray(yaw_rad, dtype=float)
    return np.stack([np.cos(half), np.zeros_like(half), np.zeros_like(half), np.sin(half)], axis=1)


def seconds(t_ns: Int64Array) -> FloatArray:
    """Seconds since :data:`T0_NS`."""
    return (np.asarray(t_ns) - T0_NS).astype(np.float64) * 1e-9


def lawnmower(t_ns: Int64Array) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A smooth test path: ``p_n`` (m), ``v_n`` (m/s), heading (rad) at stamps ``t_ns``.

    North-going lines 40 m long joined by half circles of radius 5 m at 0.5 m/s,
    at a depth oscillating around 3 m.
    """
    t = seconds(t_ns)
    speed = 0.5
    x = speed * t  # arc length
    n_s, e_s = np.zeros_like(t), np.zeros_like(t)
    heading = np.zeros_like(t)
    line, radius = 40.0, 5.0
    period = 2 * line + 2 * np.pi * radius
    s = np.mod(x, period)
    lap = np.floor(x / period)
    east0 = lap * 4 * radius
    # leg 1: north along e = east0
    m1 = s < line
    n_s[m1], e_s[m1], heading[m1] = s[m1], east0[m1], 0.0
    # turn 1: clockwise half circle to e = east0 + 2 r
    m2 = (s >= line) & (s < line + np.pi * radius)
    a = (s[m2] - line) / radius
    n_s[m2] = line + radius * np.sin(a)
    e_s[m2] = east0[m2] + radius * (1 - np.cos(a))
    heading[m2] = a
    # leg 2: south
    m3 = (s >= line + np.pi * radius) & (s < 2 * line + np.pi * radius)
    b = s[m3] - line - np.pi * radius
    n_s[m3], e_s[m3], heading[m3] = line - b, east0[m3] + 2 * radius, np.pi
    # turn 2: anticlockwise half circle to e = east0 + 4 r
    m4 = s >= 2 * line + np.pi * radius
    c = (s[m4] - 2 * line - np.pi * radius) / radius
    n_s[m4] = -radius * np.sin(c)
    e_s[m4] = east0[m4] + 2 * radius + radius * (1 - np.cos(c))
    heading[m4] = np.pi - c
    p = np.stack([n_s, e_s, 3.0 + 0.5 * np.sin(0.05 * t)], axis=1)
    v = np.stack(
        [speed * np.cos(heading), speed * np.sin(heading), 0.025 * np.cos(0.05 * t)], axis=1
    )
    return p, v, heading


def lawnmower_reference(duration_s: float, rate_hz: float) -> TimedReference:
    """:func:`lawnmower` as a timed reference with a known constant current."""
    t_ns = stamps(duration_s, rate_hz)
    p, v, heading = lawnmower(t_ns)
    c_n = np.tile([0.1, -0.05, 0.0], (t_ns.shape[0], 1))
    return TimedReference(
        t_ns=t_ns,
        p_n=p,
        q_nb_wxyz=yaw_quaternions(heading),
        v_n=v,
        velocity_measured=True,
        c_n=c_n,
        description="lawnmower test path",
    )
