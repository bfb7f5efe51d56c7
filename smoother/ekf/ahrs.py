"""The AHRS measurement of the extended EKFs: the sensor frame's heading, or its Euler angles.

An AHRS reports the orientation ``R_ns`` of its sensor frame in NED
(:class:`smoother.streams.AttitudeSamples`); with its mounting ``R_b_s`` the model is
``M = R(q) R_b_s`` with the polynomial ``R(q) = I + 2 w S(u) + 2 S(u)^2`` of
:mod:`smoother.ekf.attitude` (the state's ``q_nb_wxyz``, not normalised, so that ``H``
is its exact derivative):

- heading (``[sensors.ahrs] factor = "heading"``, and every heading-only source):
  ``h = yaw(M) = atan2(M_10, M_00)`` (rad), ``R = sigma_heading^2``;
- attitude: ``h = [roll, pitch, yaw](M)``, ZYX (``roll = atan2(M_21, M_22)``,
  ``pitch = -asin(M_20)``), ``R = diag(sigma_rp^2, sigma_rp^2, sigma_heading^2)``.

``dh/dq`` follows from ``dM/dq_k = (dR/dq_k) R_b_s``
(:func:`smoother.rotations.quat_wxyz_to_R_d_q`) through the derivatives of ``atan2``
and ``asin``. The angles are wrapped: :meth:`AhrsModel.near` returns ``h`` moved by
whole turns to within half a turn of the measurement, so the innovation is the
smallest angle. Sigmas are the reports' own (their covariance) where given, else the
configured ones, at least :data:`SIGMA_FLOOR_RAD`. Paper mode has no AHRS (its
filters use the paper's sensors only); the extended mode fuses it as the heading
source :func:`smoother.heading_source.choose_heading` picks.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import AhrsFactor, AhrsSpec
from smoother.ekf.layout import StateLayout
from smoother.quaternions import to_rotation_matrices
from smoother.rotations import quat_wxyz_to_R_d_q, skew
from smoother.streams import AttitudeSamples

FloatArray = NDArray[np.float64]

#: Smallest AHRS sigma per axis, rad.
SIGMA_FLOOR_RAD = 0.002


class AhrsModel:
    """``h(x)``: the AHRS sensor frame's heading (dim 1) or roll, pitch, heading (dim 3)."""

    sensor = "ahrs"

    def __init__(self, layout: StateLayout, spec: AhrsSpec, *, heading_only: bool) -> None:
        self.layout = layout
        self.R_b_s = np.asarray(spec.mounting.R_b_s, dtype=float).copy()
        self.heading_only = heading_only or spec.factor is AhrsFactor.HEADING
        self.dim = 1 if self.heading_only else 3
        self.nis_dof = self.dim
        self._configured = np.array(
            [spec.roll_pitch_sigma, spec.roll_pitch_sigma, spec.heading_sigma]
        )

    def prepare(self, ahrs: AttitudeSamples) -> tuple[FloatArray, FloatArray]:
        """Measurements (N, dim) and their noise (N, dim, dim) from the reports."""
        M = to_rotation_matrices(ahrs.q_ns_wxyz)
        yaw = np.arctan2(M[:, 1, 0], M[:, 0, 0])
        sigma = np.where(np.isfinite(ahrs.sigma_rad), ahrs.sigma_rad, self._configured)
        sigma = np.maximum(sigma, SIGMA_FLOOR_RAD)
        if self.heading_only:
            return yaw[:, None], (sigma[:, 2] ** 2)[:, None, None]
        roll = np.arctan2(M[:, 2, 1], M[:, 2, 2])
        pitch = -np.arcsin(np.clip(M[:, 2, 0], -1.0, 1.0))
        y = np.column_stack([roll, pitch, yaw])
        R = np.zeros((len(ahrs), 3, 3))
        R[:, [0, 1, 2], [0, 1, 2]] = sigma**2
        return y, R

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``h(x)`` (dim,) and ``H`` (dim, n)."""
        q = x[self.layout.q]
        S = skew(q[1:])
        M = (np.eye(3) + 2.0 * q[0] * S + 2.0 * S @ S) @ self.R_b_s  # the polynomial R(q)
        dM = np.einsum("ijk,jl->ilk", quat_wxyz_to_R_d_q(q), self.R_b_s)  # (3, 3, 4)
        horizontal = M[0, 0] ** 2 + M[1, 0] ** 2
        d_yaw = (M[0, 0] * dM[1, 0] - M[1, 0] * dM[0, 0]) / horizontal
        H = np.zeros((self.dim, self.layout.n))
        if self.heading_only:
            H[0, self.layout.q] = d_yaw
            return np.array([math.atan2(M[1, 0], M[0, 0])]), H
        level = M[2, 1] ** 2 + M[2, 2] ** 2
        d_roll = (M[2, 2] * dM[2, 1] - M[2, 1] * dM[2, 2]) / level
        d_pitch = -dM[2, 0] / math.sqrt(max(1.0 - M[2, 0] ** 2, 1e-12))
        H[:, self.layout.q] = np.vstack([d_roll, d_pitch, d_yaw])
        h = np.array(
            [
                math.atan2(M[2, 1], M[2, 2]),
                -math.asin(max(-1.0, min(1.0, M[2, 0]))),
                math.atan2(M[1, 0], M[0, 0]),
            ]
        )
        return h, H

    @staticmethod
    def near(y: FloatArray, h: FloatArray) -> FloatArray:
        """``h`` moved by whole turns to within half a turn of ``y`` (wrapped innovation)."""
        wrapped: FloatArray = y - (np.mod(y - h + math.pi, 2.0 * math.pi) - math.pi)
        return wrapped
