"""IMU preintegration over many windows at once, read out at the DVL's instants (compiled).

For each window starting at IMU sample ``s`` and each DVL instant ``j`` inside it
(IMU sample ``s + k`` before it, ``d`` seconds after that sample), the body-frame
rotation and integrated specific force since the window's start (Forster et al.,
"On-Manifold Preintegration", 2017), with the window's own gyro and accelerometer
biases ``b_g,w``, ``b_a,w`` removed from its samples (``omega_i = omega_raw,i - b_g,w``,
``f_i = f_raw,i - b_a,w``; a sample in two overlapping windows is corrected by each
window's bias):

    R_0j = prod_i Exp(omega_i dt_i) Exp(omega_{s+k} d)
    F_0j = sum_i R_0i f_i dt_i + R_0k f_{s+k} d

and their first-order responses to a change of the gyro bias ``b_g`` and the
accelerometer bias ``b_a`` (rad/s, m/s^2; body axes):

    A = d(log R)/d b_g,   B = dF/d b_g,   C = dF/d b_a,

propagated as ``B <- B - R [f]x A dt``, ``C <- C - R dt``,
``A <- Exp(omega dt)^T A - J_r(omega dt) dt``. Units: rad/s, m/s^2, s; the outputs are
dimensionless, m/s, m/s / (rad/s) and s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.compiled import compiled

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


def step_means(
    t_ns: Int64Array, omega_b: FloatArray, f_b: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The rate and specific force over each step ``[t_i, t_i+1]`` from instantaneous
    samples (the trapezoid rule), for the integration above (which holds sample ``i``
    over its step):

        omega_i' = (omega_i + omega_i+1) / 2
        f_i' = (f_i + Exp(omega_i' dt_i) f_i+1) / 2 ~ (f_i + f_i+1 + omega_i' x f_i+1 dt_i) / 2

    (the last sample is kept). Holding the sample itself lags the rotation by
    ``dt / 2`` times the change of rate: at 100 Hz a pitch rate growing to 0.13 rad/s
    tilts gravity by 0.6 mrad, 5 mm/s over a 10 s window; with the means the error is of
    the second order in ``dt``. Units: rad/s, m/s^2 (body axes), ns.
    """
    dt = np.append(np.diff(t_ns) * 1e-9, 0.0)[:, None]
    omega_next = np.vstack([omega_b[1:], omega_b[-1:]])
    f_next = np.vstack([f_b[1:], f_b[-1:]])
    omega = 0.5 * (omega_b + omega_next)
    f = 0.5 * (f_b + f_next + np.cross(omega, f_next) * dt)
    return omega, f


@compiled
def _exp_into(x: float, y: float, z: float, out: FloatArray, jr: FloatArray) -> None:
    """``out = Exp(phi)``, ``jr = J_r(phi)`` (the right Jacobian) for ``phi = (x, y, z)``.

    ``Exp = I + a [phi]x + b [phi]x^2``, ``J_r = I - b [phi]x + c [phi]x^2`` with
    ``a = sin t / t``, ``b = (1 - cos t) / t^2``, ``c = (t - sin t) / t^3``, ``t = |phi|``
    (series below 1e-4 rad)."""
    angle = np.sqrt(x * x + y * y + z * z)
    if angle < 1e-4:
        t2 = angle * angle
        a, b, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    else:
        a = np.sin(angle) / angle
        b = (1.0 - np.cos(angle)) / angle**2
        c = (angle - np.sin(angle)) / angle**3
    xx, yy, zz = -(y * y + z * z), -(x * x + z * z), -(x * x + y * y)
    jr[0, 0], jr[1, 1], jr[2, 2] = 1.0 + c * xx, 1.0 + c * yy, 1.0 + c * zz
    jr[0, 1], jr[1, 0] = b * z + c * x * y, -b * z + c * x * y
    jr[0, 2], jr[2, 0] = -b * y + c * x * z, b * y + c * x * z
    jr[1, 2], jr[2, 1] = b * x + c * y * z, -b * x + c * y * z
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[2, 2] = 1.0 - b * (x * x + y * y)
    out[0, 1] = -a * z + b * x * y
    out[1, 0] = a * z + b * x * y
    out[0, 2] = a * y + b * x * z
    out[2, 0] = -a * y + b * x * z
    out[1, 2] = -a * x + b * y * z
    out[2, 1] = a * x + b * y * z


@compiled
def _advance(
    R: FloatArray,
    F: FloatArray,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    omega: FloatArray,
    f: FloatArray,
    dt: float,
    work: FloatArray,
) -> None:
    """One step of ``dt`` seconds with rate ``omega`` and specific force ``f``, in place.

    ``work``: (5, 3, 3) scratch (``Exp(omega dt)``, ``[f]x``, ``R [f]x``, the new ``A``,
    ``J_r(omega dt)``)."""
    dR, fx, Rfx, A_new, jr = work[0], work[1], work[2], work[3], work[4]
    fx[0, 0], fx[0, 1], fx[0, 2] = 0.0, -f[2], f[1]
    fx[1, 0], fx[1, 1], fx[1, 2] = f[2], 0.0, -f[0]
    fx[2, 0], fx[2, 1], fx[2, 2] = -f[1], f[0], 0.0
    _exp_into(omega[0] * dt, omega[1] * dt, omega[2] * dt, dR, jr)
    for i in range(3):
        F[i] += (R[i, 0] * f[0] + R[i, 1] * f[1] + R[i, 2] * f[2]) * dt
        for j in range(3):
            Rfx[i, j] = R[i, 0] * fx[0, j] + R[i, 1] * fx[1, j] + R[i, 2] * fx[2, j]
    for i in range(3):
        for j in range(3):
            B[i, j] -= (Rfx[i, 0] * A[0, j] + Rfx[i, 1] * A[1, j] + Rfx[i, 2] * A[2, j]) * dt
            C[i, j] -= R[i, j] * dt
            A_new[i, j] = dR[0, i] * A[0, j] + dR[1, i] * A[1, j] + dR[2, i] * A[2, j]
            A_new[i, j] -= jr[i, j] * dt
    for i in range(3):
        r0, r1, r2 = R[i, 0], R[i, 1], R[i, 2]
        for j in range(3):
            A[i, j] = A_new[i, j]
            R[i, j] = r0 * dR[0, j] + r1 * dR[1, j] + r2 * dR[2, j]


@compiled
def _preintegrate_windows(
    dt_s: FloatArray,
    omega_b: FloatArray,
    f_b: FloatArray,
    starts: Int64Array,
    pair_window: Int64Array,
    pair_local: Int64Array,
    pair_partial_s: FloatArray,
    gyro_bias: FloatArray,
    accel_bias: FloatArray,
    R_out: FloatArray,
    F_out: FloatArray,
    A_out: FloatArray,
    B_out: FloatArray,
    C_out: FloatArray,
) -> None:
    """Fill the outputs at every pair; pairs sorted by window, then by ``local``."""
    n = pair_window.shape[0]
    work = np.zeros((5, 3, 3))
    omega, f = np.zeros(3), np.zeros(3)
    p = 0
    while p < n:
        w = pair_window[p]
        s = starts[w]
        R, F = np.eye(3), np.zeros(3)
        A, B, C = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3))
        k = 0
        while p < n and pair_window[p] == w:
            while k < pair_local[p]:
                for i in range(3):
                    omega[i] = omega_b[s + k, i] - gyro_bias[w, i]
                    f[i] = f_b[s + k, i] - accel_bias[w, i]
                _advance(R, F, A, B, C, omega, f, dt_s[s + k], work)
                k += 1
            R_out[p] = R
            F_out[p] = F
            A_out[p] = A
            B_out[p] = B
            C_out[p] = C
            for i in range(3):
                omega[i] = omega_b[s + k, i] - gyro_bias[w, i]
                f[i] = f_b[s + k, i] - accel_bias[w, i]
            _advance(
                R_out[p], F_out[p], A_out[p], B_out[p], C_out[p], omega, f, pair_partial_s[p], work
            )
            p += 1


def preintegrate_windows(
    t_ns: Int64Array,
    omega_b: FloatArray,
    f_b: FloatArray,
    *,
    starts: Int64Array,
    pair_window: Int64Array,
    pair_local: Int64Array,
    pair_partial_s: FloatArray,
    gyro_bias: FloatArray | None = None,
    accel_bias: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """``(R_0j, F_0j, A, B, C)`` at every pair (see the module docstring).

    ``t_ns``: the IMU stamps; ``omega_b`` (rad/s) and ``f_b`` (m/s^2): (N, 3) rate and
    specific force, body axes; ``starts``: each window's first IMU sample; per pair its
    window, the IMU sample before it counted from the window's start, and the seconds
    after that sample. Pairs must be sorted by window, then by ``pair_local``.
    ``gyro_bias`` (rad/s) and ``accel_bias`` (m/s^2): (len(starts), 3), each window's
    biases, removed from its samples (default zero).
    """
    n = pair_window.shape[0]
    order_ok = n < 2 or bool(
        np.all(
            (np.diff(pair_window) > 0) | ((np.diff(pair_window) == 0) & (np.diff(pair_local) >= 0))
        )
    )
    if not order_ok:
        raise ValueError("pairs must be sorted by window, then by local sample")
    R_out, F_out = np.zeros((n, 3, 3)), np.zeros((n, 3))
    A_out, B_out, C_out = np.zeros((n, 3, 3)), np.zeros((n, 3, 3)), np.zeros((n, 3, 3))
    dt_s = np.append(np.diff(t_ns) * 1e-9, 0.0)
    zero = np.zeros((starts.shape[0], 3))
    _preintegrate_windows(
        dt_s,
        np.ascontiguousarray(omega_b, dtype=np.float64),
        np.ascontiguousarray(f_b, dtype=np.float64),
        starts.astype(np.int64),
        pair_window.astype(np.int64),
        pair_local.astype(np.int64),
        pair_partial_s.astype(np.float64),
        np.ascontiguousarray(zero if gyro_bias is None else gyro_bias, dtype=np.float64),
        np.ascontiguousarray(zero if accel_bias is None else accel_bias, dtype=np.float64),
        R_out,
        F_out,
        A_out,
        B_out,
        C_out,
    )
    return R_out, F_out, A_out, B_out, C_out


@compiled
def _rebias(
    R0: FloatArray,
    F0: FloatArray,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    delta_g: FloatArray,
    delta_a: FloatArray,
    R_out: FloatArray,
    F_out: FloatArray,
) -> None:
    """``R = R0 Exp(A delta_g)``, ``F = F0 + B delta_g + C delta_a`` at every pair (the
    deltas per pair)."""
    dR = np.zeros((3, 3))
    jr = np.zeros((3, 3))
    for p in range(R0.shape[0]):
        phi = np.zeros(3)
        g, a = delta_g[p], delta_a[p]
        for i in range(3):
            phi[i] = A[p, i, 0] * g[0] + A[p, i, 1] * g[1] + A[p, i, 2] * g[2]
        _exp_into(phi[0], phi[1], phi[2], dR, jr)
        for i in range(3):
            for j in range(3):
                R_out[p, i, j] = (
                    R0[p, i, 0] * dR[0, j] + R0[p, i, 1] * dR[1, j] + R0[p, i, 2] * dR[2, j]
                )
            F_out[p, i] = F0[p, i]
            for k in range(3):
                F_out[p, i] += B[p, i, k] * g[k] + C[p, i, k] * a[k]


def rebiased(
    R0: FloatArray,
    F0: FloatArray,
    A: FloatArray,
    B: FloatArray,
    C: FloatArray,
    *,
    delta_g: FloatArray,
    delta_a: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """``(R_0j, F_0j)`` for biases changed by ``delta_g`` (rad/s) and ``delta_a`` (m/s^2)
    (each (3,), or (n, 3): per pair) to first order, from a preintegration and its
    Jacobians (Forster et al. eq. 44): no re-integration. Its error is second order in
    the rotation ``A delta_g``: for 3.5 mrad over a 2 s window about 1e-5 rad and 1e-4
    m/s."""
    R_out, F_out = np.empty_like(R0), np.empty_like(F0)
    shape = (R0.shape[0], 3)
    _rebias(
        R0,
        F0,
        A,
        B,
        C,
        np.ascontiguousarray(np.broadcast_to(delta_g, shape), dtype=np.float64),
        np.ascontiguousarray(np.broadcast_to(delta_a, shape), dtype=np.float64),
        R_out,
        F_out,
    )
    return R_out, F_out
