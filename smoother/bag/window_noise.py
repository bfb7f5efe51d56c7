"""The errors of the DVL mounting fit's equations within a window, and their whitening.

Each equation of a window (:mod:`smoother.bag.dvl_mounting`) compares the DVL velocity
at ``tau`` seconds after the window's start with the IMU's integrated specific force; its
errors, per axis of the window's start frame ``b0``:

- the DVL's white noise, ``sigma_dvl^2 / count`` (``count`` samples averaged);
- the accelerometer's white noise (density ``q_a``): a velocity random walk,
  ``q_a^2 K_0``; its bias random walk (``q_ba``): ``q_ba^2 K_1``;
- across gravity only (the two axes normal to it): the gyro's white noise (``q_g``) and bias
  random walk (``q_bg``) tilt gravity by a random walk and its integral,
  ``g^2 (q_g^2 K_1 + q_bg^2 K_2)``;

with ``K_k(s, t) = int_0^min(s,t) (s - u)^k (t - u)^k / k!^2 du``, the covariance of the
``k``-fold integral of unit white noise:

    K_0 = s,   K_1 = s^2 t / 2 - s^3 / 6,   K_2 = (d^2 s^3 / 3 + d s^4 / 2 + s^5 / 5) / 4

for ``s <= t``, ``d = t - s`` (the biases' turn-on values are unknowns of the fit, not
errors). The integrated errors are smooth and correlated along the window: on a
consumer-grade IMU (BlueROV2: 0.004 m/s^2/sqrt(Hz), 6e-3 m/s^3/sqrt(Hz)) they are
several times the DVL's noise over 10 s, and equations weighed alike are dominated by
them. Whitening each window by its covariance (Cholesky ``L``) and removing the window's
free ``v0 + g0 tau`` in the whitened space gives the generalised least-squares
solution. Units: m/s, s, the densities as configured (SI).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Gravity, m/s^2 (its magnitude only scales the gyro's errors).
GRAVITY = 9.81
#: A floor on every equation's error sigma, m/s (a configuration without noise would leave
#: a singular covariance).
SIGMA_FLOOR_M_S = 1e-4
#: Windows with fewer equations than this are left out (``v0`` and ``g0`` take 2 of them
#: per axis).
MIN_ROWS = 4


@dataclass(frozen=True)
class ErrorDensities:
    """White-noise and bias random-walk densities of the IMU (``gyro_noise``
    rad/s/sqrt(Hz), ``gyro_walk`` rad/s^2/sqrt(Hz), ``accel_noise`` m/s^2/sqrt(Hz),
    ``accel_walk`` m/s^3/sqrt(Hz)) and the DVL's noise sigma (m/s)."""

    gyro_noise: float
    gyro_walk: float
    accel_noise: float
    accel_walk: float
    dvl_sigma: float


def integrated_noise_kernels(s_t: FloatArray, t_t: FloatArray) -> tuple[FloatArray, ...]:
    """``(K_0, K_1, K_2)`` at the time pairs ``(s, t)`` (s, any shapes broadcasting)."""
    s = np.minimum(s_t, t_t)
    d = np.abs(t_t - s_t)
    k0 = s
    k1 = d * s**2 / 2.0 + s**3 / 3.0
    k2 = (d**2 * s**3 / 3.0 + d * s**4 / 2.0 + s**5 / 5.0) / 4.0
    return k0, k1, k2


def window_covariances(
    tau_s: FloatArray, count: FloatArray, densities: ErrorDensities
) -> tuple[FloatArray, FloatArray]:
    """Covariances (m, n, n) of ``m`` windows' ``n`` equations at ``tau_s`` (m, n), each
    the mean of ``count`` (m, n) DVL samples: along gravity, and across it."""
    k0, k1, k2 = integrated_noise_kernels(tau_s[:, :, None], tau_s[:, None, :])
    eye = np.eye(tau_s.shape[1])
    along = (
        (densities.dvl_sigma**2 / count)[:, :, None] * eye
        + densities.accel_noise**2 * k0
        + densities.accel_walk**2 * k1
        + SIGMA_FLOOR_M_S**2 * eye
    )
    across = along + GRAVITY**2 * (densities.gyro_noise**2 * k1 + densities.gyro_walk**2 * k2)
    return along, across


def _frames(down: FloatArray) -> FloatArray:
    """Rotations (m, 3, 3) whose third column is the unit vector ``down`` (m, 3)."""
    z = down / np.linalg.norm(down, axis=1, keepdims=True)
    helper = np.where(np.abs(z[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


@dataclass(frozen=True)
class _Group:
    """Windows with the same number of kept equations: their rows (m, n), frames
    (m, 3, 3: columns across, across, along gravity) and operators (m, n, n)."""

    rows: Int64Array
    frames: FloatArray
    along: FloatArray
    across: FloatArray


@dataclass(frozen=True)
class Whitening:
    """Per window, the operator ``P~ L^-1`` on each axis of a gravity-aligned frame:
    whitening by the covariance, then removing the whitened ``[1, tau]``.

    ``expected_m_s``: the RMS (over the kept equations, the 3 axes summed) that the errors
    modelled leave after the unweighted removal of ``v0 + g0 tau``, m/s: what a fit that
    explains the data leaves."""

    groups: tuple[_Group, ...]
    expected_m_s: float

    @classmethod
    def build(
        cls,
        window: Int64Array,
        tau_s: FloatArray,
        count: Int64Array,
        *,
        keep: NDArray[np.bool_],
        down: FloatArray,
        densities: ErrorDensities,
    ) -> Whitening:
        """For equations sorted by ``window`` (their ``tau_s``, sample ``count``, ``keep``)
        and each window's direction of gravity ``down`` (by window index, start frame)."""
        kept = np.flatnonzero(keep)
        windows, first, sizes = np.unique(window[kept], return_index=True, return_counts=True)
        groups = []
        squares, rows_used = 0.0, 0
        for n in np.unique(sizes[sizes >= MIN_ROWS]).tolist():
            these = sizes == n
            rows = kept[first[these][:, None] + np.arange(n)]
            tau = tau_s[rows]
            along, across = window_covariances(tau, count[rows].astype(np.float64), densities)
            basis = np.stack([np.ones_like(tau), tau - tau.mean(axis=1, keepdims=True)], axis=2)
            P = np.eye(n) - basis @ np.linalg.pinv(basis)  # the unweighted removal
            squares += float(np.einsum("mij,mjk,mki->", P, along + 2.0 * across, P))
            operators = []
            for covariance in (along, across):
                L_inv = np.linalg.inv(np.linalg.cholesky(covariance))
                Q = np.linalg.qr(L_inv @ basis)[0]
                operators.append(L_inv - Q @ (np.swapaxes(Q, 1, 2) @ L_inv))
            rows_used += rows.size
            groups.append(
                _Group(
                    rows=rows,
                    frames=_frames(down[windows[these]]),
                    along=operators[0],
                    across=operators[1],
                )
            )
        expected = float(np.sqrt(squares / rows_used)) if rows_used else 0.0
        return cls(groups=tuple(groups), expected_m_s=expected)

    def apply(self, columns: FloatArray) -> FloatArray:
        """The whitened equations (n_rows, 3, p) of (n_rows, 3, p) ``columns``; rows not
        kept, and windows with fewer than :data:`MIN_ROWS` kept rows, are zero."""
        out = np.zeros_like(columns)
        for group in self.groups:
            Y = np.einsum("mba,mnbp->mnap", group.frames, columns[group.rows])
            white = np.empty_like(Y)
            white[:, :, :2] = np.einsum("mij,mjap->miap", group.across, Y[:, :, :2])
            white[:, :, 2] = np.einsum("mij,mjp->mip", group.along, Y[:, :, 2])
            out[group.rows] = white
        return out
