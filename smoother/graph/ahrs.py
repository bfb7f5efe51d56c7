"""The AHRS in the graph: its reports at the keyframes, their factors, the heading bias.

Reports within ``ahrs_window_s / 2`` of a keyframe are *predicted to the keyframe
through the gyro* and averaged, as the magnetometer's are
(:mod:`smoother.graph.measurements`): with the body rotation ``phi_b = R_b_imu (G(t_k)
- G(t_s))`` from the report to the keyframe, ``R_nb(t_k) = R_nb(t_s) Exp(phi_b)``, so
the sensor's orientation there is ``R_ns(t_k) = R_ns(t_s) Exp(R_b_s^T phi_b)``
(quaternions, averaged after aligning their signs). The sigma of a keyframe's
attitude is the reports' own (their covariance, else ``[sensors.ahrs]``) and not
divided by the number of reports: an attitude filter's output is not white noise.
It is at least ``ahrs_sigma_floor`` per axis.

Each keyframe with reports gets one factor (:mod:`factors.attitude`): the heading
(``[sensors.ahrs] factor = "heading"``, and always for a heading-only source) or the
whole attitude, with the mission-wide heading bias ``H(0)`` when ``heading_bias`` is
on (prior: zero with ``heading_bias_sigma``).
"""

from __future__ import annotations

import math

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.attitude import ahrs_attitude_factor, ahrs_heading_factor
from factors.keys import AHRS_HEADING_BIAS_KEY
from smoother.config.model import AhrsFactor, AhrsSpec
from smoother.graph.measurements import HeldSignal, nearest_keyframes
from smoother.quaternions import multiply, normalize, to_rotation_matrices, yaw
from smoother.streams import AttitudeSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


def _exp_quaternions(phi: FloatArray) -> FloatArray:
    """``q_wxyz`` of ``Exp(phi)`` row by row, (N, 4)."""
    angle = np.linalg.norm(phi, axis=1)
    half = 0.5 * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(angle > 1e-12, np.sin(half) / angle, 0.5)
    return np.column_stack([np.cos(half), phi * factor[:, None]])


def keyframe_attitudes(
    keyframes_ns: Int64Array,
    ahrs: AttitudeSamples,
    *,
    R_b_s: FloatArray,
    R_b_imu: FloatArray,
    gyro: HeldSignal,
    window_s: float,
) -> tuple[FloatArray, FloatArray, Int64Array]:
    """``q_ns_wxyz`` (K, 4) at each keyframe, the reports' mean sigmas (K, 3) and counts.

    Rows without reports are NaN (module docstring)."""
    owner, near = nearest_keyframes(keyframes_ns, ahrs.t_ns, window_s)
    owner, t_near = owner[near], ahrs.t_ns[near]
    phi_b = (gyro.integral(keyframes_ns[owner]) - gyro.integral(t_near)) @ np.asarray(R_b_imu).T
    q = multiply(ahrs.q_ns_wxyz[near], _exp_quaternions(phi_b @ np.asarray(R_b_s)))
    count = np.bincount(owner, minlength=len(keyframes_ns)).astype(np.int64)
    q_mean = np.full((len(keyframes_ns), 4), np.nan)
    sigma = np.full((len(keyframes_ns), 3), np.nan)
    if owner.size:
        _, first = np.unique(owner, return_index=True)
        reference = np.zeros((len(keyframes_ns), 4))
        reference[owner[first]] = q[first]
        q *= np.where(np.sum(q * reference[owner], axis=1) < 0.0, -1.0, 1.0)[:, None]
        sums = np.zeros((len(keyframes_ns), 4))
        np.add.at(sums, owner, q)
        has = count > 0
        q_mean[has] = normalize(sums[has])
        sigma_sums = np.zeros((len(keyframes_ns), 3))
        finite = np.isfinite(ahrs.sigma_rad[near])
        np.add.at(sigma_sums, owner, np.where(finite, ahrs.sigma_rad[near], 0.0))
        given = np.zeros((len(keyframes_ns), 3))
        np.add.at(given, owner, finite.astype(np.float64))
        with np.errstate(invalid="ignore", divide="ignore"):
            sigma = np.where(given > 0, sigma_sums / np.maximum(given, 1.0), np.nan)
        infinite = np.zeros((len(keyframes_ns), 3), dtype=bool)
        np.logical_or.at(infinite, owner, np.isinf(ahrs.sigma_rad[near]))
        sigma[infinite] = np.inf
    return q_mean, sigma, count


class AhrsTerms:
    """The AHRS factors of a mission's keyframes (module docstring); no AHRS: none."""

    def __init__(
        self,
        ahrs: AttitudeSamples | None,
        spec: AhrsSpec | None,
        keyframes_ns: Int64Array,
        *,
        R_b_imu: FloatArray,
        gyro: HeldSignal,
        window_s: float,
        sigma_floor: float,
    ) -> None:
        count = len(keyframes_ns)
        self.spec = spec
        self.q_ns = np.full((count, 4), np.nan)
        self.sigma = np.full((count, 3), np.nan)
        self.heading_only = True
        self.bias_key: int | None = None
        if ahrs is None or spec is None or len(ahrs) == 0:
            return
        self.R_b_s = np.asarray(spec.mounting.R_b_s, dtype=float)
        q, reported, reports = keyframe_attitudes(
            keyframes_ns, ahrs, R_b_s=self.R_b_s, R_b_imu=R_b_imu, gyro=gyro, window_s=window_s
        )
        configured = np.array([spec.roll_pitch_sigma, spec.roll_pitch_sigma, spec.heading_sigma])
        sigma = np.where(np.isnan(reported), configured, reported)
        self.q_ns = q
        self.sigma = np.where(reports[:, None] > 0, np.maximum(sigma, sigma_floor), np.nan)
        self.heading_only = ahrs.heading_only or spec.factor is AhrsFactor.HEADING
        self.bias_key = AHRS_HEADING_BIAS_KEY if spec.heading_bias else None

    def factors(self, k: int, pose_key: int) -> list[gtsam.NonlinearFactor]:
        """The AHRS factor of keyframe ``k`` (none without reports there)."""
        if not math.isfinite(self.sigma[k, 2]):
            return []
        if self.heading_only:
            yaw_k = float(yaw(self.q_ns[k : k + 1])[0])
            factor = ahrs_heading_factor(
                pose_key,
                yaw_k,
                R_b_s=self.R_b_s,
                sigma=float(self.sigma[k, 2]),
                bias_key=self.bias_key,
            )
        else:
            factor = ahrs_attitude_factor(
                pose_key,
                to_rotation_matrices(self.q_ns[k : k + 1])[0],
                R_b_s=self.R_b_s,
                sigmas=self.sigma[k],
                bias_key=self.bias_key,
            )
        return [factor]

    def global_keys(self) -> list[int]:
        """The heading bias key, when it is estimated."""
        return [] if self.bias_key is None else [self.bias_key]

    def prior(self) -> tuple[list[gtsam.NoiseModelFactor], gtsam.Values]:
        """The heading bias prior (zero, ``heading_bias_sigma``) and its initial value."""
        values = gtsam.Values()
        if self.bias_key is None or self.spec is None:
            return [], values
        noise = gtsam.noiseModel.Isotropic.Sigma(1, self.spec.heading_bias_sigma)
        values.insert(self.bias_key, np.zeros(1))
        return [gtsam.PriorFactorVector(self.bias_key, np.zeros(1), noise)], values

    def first_yaw(self) -> float | None:
        """The body's yaw (rad) from the first keyframe with reports, for the alignment."""
        rows = np.flatnonzero(np.isfinite(self.sigma[:, 2]))
        if rows.size == 0:
            return None
        R_nb = to_rotation_matrices(self.q_ns[rows[:1]])[0] @ self.R_b_s.T
        return math.atan2(R_nb[1, 0], R_nb[0, 0])
