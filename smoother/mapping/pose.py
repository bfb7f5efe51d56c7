"""A trajectory's pose and marginal covariances at any stamps inside it, interpolated on SE(3).

Between output stamps ``t_k <= t <= t_k+1`` with ``s = (t - t_k) / (t_k+1 - t_k)``:

    T(t) = T_k Exp(s Log(T_k^-1 T_k+1)),    T = [R_nb, p_n; 0, 1]

(the constant-twist path between the two poses, body-frame increment), with the
SE(3) exponential ``Exp([rho, phi]) = [Exp(phi), V(phi) rho]`` and
``V(phi) = I + (1 - cos a) / a^2 S(phi) + (a - sin a) / a^3 S(phi)^2``, ``a = |phi|``.
The covariances ``cov_p_n`` (m^2, NED) and ``cov_theta_b`` (rad^2, body, right
perturbation) are interpolated linearly in ``s``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother import quaternions
from smoother.estimate import Estimate

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_SMALL_ANGLE = 1e-6  # rad: below this the series of V and its inverse are used


def _skew(v: FloatArray) -> FloatArray:
    """(N, 3, 3) cross-product matrices of (N, 3) vectors."""
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -v[:, 2], v[:, 1]
    out[:, 1, 0], out[:, 1, 2] = v[:, 2], -v[:, 0]
    out[:, 2, 0], out[:, 2, 1] = -v[:, 1], v[:, 0]
    return out


def so3_exp(phi: FloatArray) -> FloatArray:
    """(N, 3, 3) rotations ``Exp(phi)`` of (N, 3) rotation vectors (Rodrigues)."""
    angle = np.linalg.norm(phi, axis=1)
    K = _skew(phi)
    small = angle < _SMALL_ANGLE
    safe = np.where(small, 1.0, angle)
    a = np.where(small, 1.0 - angle**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    result: FloatArray = np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
    return result


def so3_log(R: FloatArray) -> FloatArray:
    """(N, 3) rotation vectors of (N, 3, 3) rotations (angles below pi)."""
    cos_angle = np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    vee = np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1
    )
    small = angle < _SMALL_ANGLE
    sin_angle = np.sin(np.where(small, 1.0, angle))
    factor = np.where(small, 0.5 + angle**2 / 12.0, angle / (2.0 * sin_angle))
    result: FloatArray = factor[:, None] * vee
    return result


def _v_matrices(phi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``V(phi)`` and ``V(phi)^-1`` (N, 3, 3) of the SE(3) exponential (module docstring)."""
    angle = np.linalg.norm(phi, axis=1)
    K = _skew(phi)
    K2 = K @ K
    small = angle < _SMALL_ANGLE
    safe = np.where(small, 1.0, angle)
    b = np.where(small, 0.5 - angle**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    c = np.where(small, 1.0 / 6.0 - angle**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    half = safe / 2.0
    d = np.where(small, 1.0 / 12.0, (1.0 - half / np.tan(half)) / safe**2)
    V = np.eye(3) + b[:, None, None] * K + c[:, None, None] * K2
    V_inv = np.eye(3) - 0.5 * K + d[:, None, None] * K2
    return V, V_inv


@dataclass(frozen=True)
class PosesAt:
    """Poses at requested stamps: ``inside`` (M,) says which stamps lie within the
    trajectory; the arrays hold the rows of those stamps only (``R_nb`` (K, 3, 3), ``p_n``
    (K, 3) m NED, ``cov_p_n`` (K, 3, 3) m^2, ``cov_theta_b`` (K, 3, 3) rad^2)."""

    inside: BoolArray
    R_nb: FloatArray
    p_n: FloatArray
    cov_p_n: FloatArray
    cov_theta_b: FloatArray


def poses_at(estimate: Estimate, t_ns: Int64Array) -> PosesAt:
    """The estimate's poses and covariances at ``t_ns``, interpolated on SE(3)."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    inside = (t_ns >= estimate.t_ns[0]) & (t_ns <= estimate.t_ns[-1]) if len(estimate) else t_ns < 0
    t = t_ns[inside]
    k = np.clip(np.searchsorted(estimate.t_ns, t, side="right") - 1, 0, max(len(estimate) - 2, 0))
    k1 = np.minimum(k + 1, len(estimate) - 1)
    span = (estimate.t_ns[k1] - estimate.t_ns[k]).astype(float)
    s = np.where(span > 0, (t - estimate.t_ns[k]) / np.where(span > 0, span, 1.0), 0.0)
    R_all = quaternions.to_rotation_matrices(estimate.q_nb_wxyz)
    R0, R1 = R_all[k], R_all[k1]
    p0, p1 = estimate.p_n[k], estimate.p_n[k1]
    # body-frame increment T_k^-1 T_k+1 = [R0^T R1, R0^T (p1 - p0)]
    phi = so3_log(np.einsum("nji,njk->nik", R0, R1))
    _, V_inv = _v_matrices(phi)
    rho = np.einsum("nij,nj->ni", V_inv, np.einsum("nji,nj->ni", R0, p1 - p0))
    V_s, _ = _v_matrices(s[:, None] * phi)
    R = R0 @ so3_exp(s[:, None] * phi)
    p = p0 + np.einsum("nij,nj->ni", R0, np.einsum("nij,nj->ni", V_s, s[:, None] * rho))
    w = s[:, None, None]
    return PosesAt(
        inside=inside,
        R_nb=R,
        p_n=p,
        cov_p_n=(1.0 - w) * estimate.cov_p_n[k] + w * estimate.cov_p_n[k1],
        cov_theta_b=(1.0 - w) * estimate.cov_theta_b[k] + w * estimate.cov_theta_b[k1],
    )
