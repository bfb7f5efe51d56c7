"""The magnetometer's rotation against the IMU, from the gyro (when the recording has it).

A calibrated field ``c = R_mag_n m_n`` turns with the body: over a pair of samples
``t1 < t2`` (``PAIR_S`` apart)

    c(t2) = X dR^T X^T c(t1),   X = R_mag_imu,   dR = prod Exp((omega_imu - b_g) dt)

with ``dR`` the gyro's rotation over the pair and ``b_g`` its bias (IMU frame, a nuisance).
With ``X = Exp(phi) X_0`` about the configured ``X_0 = R_mag_b R_b_imu``, Gauss-Newton on
``phi`` and ``b_g`` (forward-difference Jacobian, six unknowns) gives the misalignment
``phi`` (rad, magnetometer frame) and its 1-sigma ``s^2 (J^T J)^-1``; it is determined
when every component's sigma is below ``DETERMINED_SIGMA_DEG`` (a recording that turns
about one axis leaves the rotation about that axis free). Then the magnetometer's mounting
is ``R_b_mag = R_b_mag,configured Exp(-phi)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.identify.least_squares import levenberg_marquardt
from smoother.rotations import so3_exp
from smoother.streams import ImuSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

PAIR_S = 0.5
DETERMINED_SIGMA_DEG = 0.5
_MAX_PAIRS = 3000
_STEP = 1e-7


@dataclass(frozen=True)
class Misalignment:
    """``phi`` (3,) rad and its 1-sigma; ``determined``; the mounting it gives."""

    phi: FloatArray
    sigma: FloatArray
    determined: bool
    pairs: int

    def R_b_mag(self, configured: FloatArray) -> FloatArray:
        """The magnetometer's orientation in the body frame with this misalignment."""
        result: FloatArray = configured @ so3_exp(-self.phi)
        return result


def fit_misalignment(
    t_mag: Int64Array,
    calibrated: FloatArray,
    imu: ImuSamples,
    *,
    R_b_imu: FloatArray,
    R_b_mag: FloatArray,
) -> Misalignment | None:
    """Fit ``phi`` (module docstring); ``None`` when no pair of samples spans the gyro."""
    inside = (t_mag >= imu.t_ns[0]) & (t_mag <= imu.t_ns[-1])
    t, c = t_mag[inside], calibrated[inside]
    first, second = _pairs(t)
    if first.shape[0] < 10:
        return None
    gyro = _orientation_of(imu)
    nearest = np.clip(np.searchsorted(imu.t_ns, t), 0, len(imu) - 1)
    Q = gyro[nearest]
    dR = np.einsum("nji,njk->nik", Q[first], Q[second])  # Q(t1)^T Q(t2)
    dt = (t[second] - t[first]).astype(np.float64) * 1e-9
    c1, c2 = c[first], c[second]
    field = float(np.mean(np.linalg.norm(c, axis=1)))
    X0 = R_b_mag.T @ R_b_imu

    def cost(x: FloatArray) -> FloatArray:
        X = so3_exp(x[:3]) @ X0
        correction = _exp_many(-x[3:] * dt[:, None])  # Exp(-b_g dt)
        turned = np.einsum("nij,njk->nik", dR, correction)
        predicted = np.einsum("ij,nkj,lk,nl->ni", X, turned, X, c1)
        result: FloatArray = ((c2 - predicted) / field).ravel()
        return result

    def jacobian(x: FloatArray) -> FloatArray:
        base = cost(x)
        columns = []
        for k in range(6):
            shifted = x.copy()
            shifted[k] += _STEP
            columns.append((cost(shifted) - base) / _STEP)
        return np.column_stack(columns)

    unbounded = np.full(6, np.inf)
    x = levenberg_marquardt(
        cost, jacobian, np.zeros(6), bounds=(-unbounded, unbounded), scale=np.full(6, 0.01)
    )
    residual, J = cost(x), jacobian(x)
    s2 = float(residual @ residual) / max(1, residual.shape[0] - 6)
    covariance = s2 * np.linalg.pinv(J.T @ J)
    sigma = np.sqrt(np.maximum(np.diag(covariance)[:3], 0.0))
    determined = bool(np.all(sigma < math.radians(DETERMINED_SIGMA_DEG)))
    return Misalignment(phi=x[:3], sigma=sigma, determined=determined, pairs=int(first.shape[0]))


def _exp_many(phi: FloatArray) -> FloatArray:
    """Rodrigues' formula for rotation vectors (N, 3) -> (N, 3, 3)."""
    angle = np.linalg.norm(phi, axis=1)
    safe = np.maximum(angle, 1e-12)
    a = np.where(angle > 1e-8, np.sin(safe) / safe, 1.0)
    b = np.where(angle > 1e-8, (1.0 - np.cos(safe)) / safe**2, 0.5)
    K = np.zeros((phi.shape[0], 3, 3))
    K[:, 0, 1], K[:, 0, 2] = -phi[:, 2], phi[:, 1]
    K[:, 1, 0], K[:, 1, 2] = phi[:, 2], -phi[:, 0]
    K[:, 2, 0], K[:, 2, 1] = -phi[:, 1], phi[:, 0]
    result: FloatArray = np.eye(3) + a[:, None, None] * K + b[:, None, None] * (K @ K)
    return result


def _pairs(t: Int64Array) -> tuple[Int64Array, Int64Array]:
    """Sample pairs about :data:`PAIR_S` apart, at most :data:`_MAX_PAIRS`."""
    later = np.searchsorted(t, t + round(PAIR_S * 1e9))
    usable = np.flatnonzero(later < t.shape[0])
    usable = usable[:: max(1, usable.shape[0] // _MAX_PAIRS)]
    return usable.astype(np.int64), later[usable].astype(np.int64)


def _orientation_of(imu: ImuSamples) -> FloatArray:
    """The gyro's own orientation ``Q(t)`` (N, 3, 3) from the first sample, composed sample
    by sample: ``Q_{i+1} = Q_i Exp(omega_i dt_i)``."""
    dt = np.diff(imu.t_ns).astype(np.float64) * 1e-9
    Q = np.empty((len(imu), 3, 3))
    Q[0] = np.eye(3)
    for i, (omega, h) in enumerate(zip(imu.omega_imu[:-1], dt, strict=True)):
        Q[i + 1] = Q[i] @ so3_exp(omega * h)
    return Q
