"""The simulated AHRS: the IMU's own attitude filter output, with its errors and its north.

On the IMU instants the AHRS reports the orientation of the IMU frame in its
reference NED frame: with magnetic north (``AhrsErrors.north = "magnetic"``) that is
``R_mi = Rz(-D) R_ni`` for the field's declination ``D`` (true north as given,
``"true"``). Its errors are a rotation about the reference frame's axes,
``R_reported = Exp(e) R_mi`` with

    e = [w_roll, w_pitch, w_heading + g + b]

``w`` white (per report), ``g`` a first-order Gauss-Markov heading wander
(``g_k+1 = a g_k + sqrt(1 - a^2) s n_k``, ``a = exp(-dt / tau)``, stationary RMS ``s``),
``b`` the constant heading bias. The generator is the run's own (seeded from the
mission seed apart from the other error sources), so the IMU and the other sensors
keep their errors whatever the AHRS does.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smoother.quaternions import multiply, normalize
from smoother.simulate.recording_options import AhrsErrors

FloatArray = NDArray[np.float64]

#: Spawn key of the AHRS's generator under the mission seed (apart from ErrorStreams').
_SPAWN_KEY = 1001


def yaw_quaternions(yaw: FloatArray) -> FloatArray:
    """``q_wxyz`` of ``Rz(yaw)`` (N, 4)."""
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.column_stack([np.cos(half), zeros, zeros, np.sin(half)])


def small_rotations(e: FloatArray) -> FloatArray:
    """``q_wxyz`` of ``Exp(e)`` row by row (N, 4)."""
    angle = np.linalg.norm(e, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(angle > 1e-12, np.sin(0.5 * angle) / angle, 0.5)
    return np.column_stack([np.cos(0.5 * angle), e * factor[:, None]])


class AhrsSynthesizer:
    """Reported orientations from the true ones, chunk by chunk (module docstring)."""

    def __init__(
        self, errors: AhrsErrors, *, seed: int, rate_hz: float, declination: float, perfect: bool
    ) -> None:
        self.errors = errors
        self.perfect = perfect
        self.declination = declination if errors.north == "magnetic" else 0.0
        self._rng = np.random.Generator(
            np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(_SPAWN_KEY,)))
        )
        self._decay = math.exp(-1.0 / (rate_hz * errors.heading_wander_s))
        self._wander = float(self._rng.normal(0.0, math.radians(errors.heading_wander_deg)))

    def report(self, q_ni_wxyz: FloatArray) -> FloatArray:
        """The AHRS's ``q_wxyz`` of the IMU frame in its reference frame, (N, 4)."""
        q = normalize(np.asarray(q_ni_wxyz, dtype=np.float64))
        n = q.shape[0]
        reference = multiply(yaw_quaternions(np.full(n, -self.declination)), q)
        if self.perfect:
            return reference
        e = self.errors
        white = self._rng.standard_normal((n, 3)) * np.radians(
            [e.roll_pitch_sigma_deg, e.roll_pitch_sigma_deg, e.heading_sigma_deg]
        )
        drive: FloatArray = np.asarray(self._rng.standard_normal(n), dtype=np.float64) * (
            math.radians(e.heading_wander_deg) * math.sqrt(1.0 - self._decay**2)
        )
        wander = np.empty(n)
        g: float = self._wander
        for k in range(n):
            g = self._decay * g + float(drive[k])
            wander[k] = g
        self._wander = g
        white[:, 2] += wander + math.radians(e.heading_bias_deg)
        return normalize(multiply(small_rotations(white), reference))
