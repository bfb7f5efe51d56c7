"""Rigid alignment of an estimated trajectory onto a reference (Umeyama 1991, no scale).

By default nothing is aligned: a mission's start is known, and aligning would
hide the very drift being measured. As an option, the transform
``p_ref = R p_est + t`` minimising ``sum_k |p_ref_k - (R p_est_k + t)|^2`` over
the matched positions is found either over all of SE(3) (:attr:`Alignment.SE3`)
or restricted to a rotation about the NED down axis plus a translation
(:attr:`Alignment.YAW`, 4 degrees of freedom: what is unobservable for a
navigation system with gravity-levelled roll and pitch). Reports say which.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from smoother import quaternions
from smoother.errors import HydronavError
from smoother.rotations import R_to_quat_wxyz, R_to_rpy

FloatArray = NDArray[np.float64]

_MIN_POINTS = 3


class Alignment(Enum):
    """How an estimate is aligned onto the reference before errors are taken."""

    NONE = "none"
    SE3 = "se3"
    YAW = "yaw"

    @property
    def label(self) -> str:
        """Human description for reports."""
        return {
            Alignment.NONE: "none (the start is known)",
            Alignment.SE3: "Umeyama SE(3) (rotation and translation)",
            Alignment.YAW: "Umeyama yaw and translation (4 DOF)",
        }[self]


@dataclass(frozen=True)
class RigidTransform:
    """``x_ref = R_ref_est x_est + t_ref`` (m, NED) for positions; ``R_ref_est`` for
    directions and attitudes (``R_nb' = R_ref_est R_nb``)."""

    R_ref_est: FloatArray
    t_ref: FloatArray

    @staticmethod
    def identity() -> RigidTransform:
        """The transform that changes nothing."""
        return RigidTransform(R_ref_est=np.eye(3), t_ref=np.zeros(3))

    def points(self, p_n: FloatArray) -> FloatArray:
        """Transformed positions (N, 3)."""
        result: FloatArray = np.asarray(p_n) @ self.R_ref_est.T + self.t_ref
        return result

    def vectors(self, v_n: FloatArray) -> FloatArray:
        """Rotated free vectors (N, 3): velocities, currents."""
        result: FloatArray = np.asarray(v_n) @ self.R_ref_est.T
        return result

    def attitudes(self, q_nb_wxyz: FloatArray) -> FloatArray:
        """Rotated attitudes (N, 4): ``q_ref_b = q_ref_est (x) q_est_b``."""
        return quaternions.multiply(R_to_quat_wxyz(self.R_ref_est), np.asarray(q_nb_wxyz))

    def covariances(self, cov_n: FloatArray) -> FloatArray:
        """Rotated covariances (N, 3, 3) of NED vectors: ``R P R^T``."""
        R = self.R_ref_est
        result: FloatArray = np.einsum("ij,njk,lk->nil", R, np.asarray(cov_n), R)
        return result

    def as_dict(self) -> dict[str, float | list[float]]:
        """Roll, pitch, yaw (deg) of ``R_ref_est`` and ``t_ref`` (m), for metrics files."""
        rpy_deg = np.rad2deg(R_to_rpy(self.R_ref_est))
        return {
            "roll_deg": float(rpy_deg[0]),
            "pitch_deg": float(rpy_deg[1]),
            "yaw_deg": float(rpy_deg[2]),
            "t_ref_m": [float(v) for v in self.t_ref],
        }


def umeyama(p_est: FloatArray, p_ref: FloatArray) -> RigidTransform:
    """Least-squares rotation and translation taking ``p_est`` (N, 3) onto ``p_ref`` (N, 3).

    Umeyama (1991), without scale: with centred point sets ``X``, ``Y`` and
    ``Sigma = Y^T X / N = U D V^T``, ``R = U S V^T`` where
    ``S = diag(1, 1, det(U) det(V))`` keeps a proper rotation, and
    ``t = mean(Y) - R mean(X)``.
    """
    X, Y = _checked(p_est, p_ref)
    mean_x, mean_y = X.mean(axis=0), Y.mean(axis=0)
    sigma = (Y - mean_y).T @ (X - mean_x) / X.shape[0]
    U, _, Vt = np.linalg.svd(sigma)
    S = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(U) * np.linalg.det(Vt)) or 1.0)])
    R = U @ S @ Vt
    return RigidTransform(R_ref_est=R, t_ref=mean_y - R @ mean_x)


def umeyama_yaw(p_est: FloatArray, p_ref: FloatArray) -> RigidTransform:
    """Least-squares rotation about the down axis plus translation (4 DOF).

    The horizontal part is a 2-D Procrustes problem: with centred north/east
    coordinates, ``psi = atan2(sum(x_n y_e - x_e y_n), sum(x_n y_n + x_e y_e))``;
    the translation is ``mean(Y) - Rz(psi) mean(X)`` (the down offset included).
    """
    X, Y = _checked(p_est, p_ref)
    mean_x, mean_y = X.mean(axis=0), Y.mean(axis=0)
    x, y = X - mean_x, Y - mean_y
    psi = float(
        np.arctan2(
            np.sum(x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]),
            np.sum(x[:, 0] * y[:, 0] + x[:, 1] * y[:, 1]),
        )
    )
    c, s = np.cos(psi), np.sin(psi)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return RigidTransform(R_ref_est=R, t_ref=mean_y - R @ mean_x)


def fit_alignment(mode: Alignment, p_est: FloatArray, p_ref: FloatArray) -> RigidTransform:
    """The transform of ``mode`` fitted on matched positions (identity for ``NONE``)."""
    if mode is Alignment.SE3:
        return umeyama(p_est, p_ref)
    if mode is Alignment.YAW:
        return umeyama_yaw(p_est, p_ref)
    return RigidTransform.identity()


def _checked(p_est: FloatArray, p_ref: FloatArray) -> tuple[FloatArray, FloatArray]:
    X = np.asarray(p_est, dtype=float)
    Y = np.asarray(p_ref, dtype=float)
    if X.shape != Y.shape or X.ndim != 2 or X.shape[1] != 3:
        raise ValueError(f"alignment needs matched (N, 3) positions, got {X.shape}, {Y.shape}")
    if X.shape[0] < _MIN_POINTS:
        raise HydronavError(
            f"alignment needs at least {_MIN_POINTS} matched positions, the estimate and the "
            f"reference overlap in {X.shape[0]}: check that their time spans overlap"
        )
    return X, Y
