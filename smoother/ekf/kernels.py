"""The compiled arithmetic of one EKF epoch (see :mod:`smoother.compiled`).

The equations are those of the modules that call these kernels, which document
them: the model steps of :mod:`smoother.ekf.kinematic` (eq. 29) and
:mod:`smoother.ekf.hydrodynamic` (eq. 24), the measurement predictions of
:mod:`smoother.ekf.measurements` (eqs. 32, 34, depth), the normalised covariance
propagation and the stacked, gated measurement update of :mod:`smoother.ekf.core`
(eqs. 36-37), the backward step of :mod:`smoother.ekf.rts` and the output moments of
:func:`smoother.ekf.runner.write_output_row`. Quaternions are ``q_nb_wxyz``;
rotations use the polynomial ``R(q) = I + 2 w S(u) + 2 S(u)^2`` of
:mod:`smoother.ekf.attitude`, exact for unit ``q`` and differentiated as a polynomial
(so that Jacobians can be checked by perturbing the four components).

State orders, as :mod:`smoother.ekf.layout` builds them (the kinematic model builds
its own layout; the hydrodynamic process checks the order of its):
kinematic ``[p_n 0:3, v_b 3:6, a_b 6:9, q 9:13, omega_b 13:16, biases]``,
hydrodynamic ``[p_n 0:3, q 3:7, v_b 7:10, omega_b 10:13, a_b 13:16, alpha_b 16:19,
biases]``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from smoother.compiled import compiled

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


# --- rotations ------------------------------------------------------------------------------


@compiled
def rotation(q: FloatArray) -> FloatArray:
    """The polynomial ``R(q)`` (3, 3) of ``q = [w, x, y, z]`` (``R_nb`` for a unit ``q``)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)
    return R


@compiled
def rotate(q: FloatArray, v: FloatArray, sign: float) -> FloatArray:
    """``R(q) v`` (``sign = 1``) or ``R(q)^T v`` (``sign = -1``):
    ``v + 2 sign w (u x v) + 2 u x (u x v)`` with ``q = [w, u]``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    ddx, ddy, ddz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    s = 2.0 * sign * w
    out = np.empty(3)
    out[0] = vx + s * cx + 2.0 * ddx
    out[1] = vy + s * cy + 2.0 * ddy
    out[2] = vz + s * cz + 2.0 * ddz
    return out


@compiled
def d_rotate(q: FloatArray, v: FloatArray, sign: float) -> FloatArray:
    """``d/dq`` (3, 4) of :func:`rotate`:
    ``d/dw = 2 sign (u x v)``, ``d/du = -2 sign w S(v) + 2 (u v^T + (u.v) I - 2 v u^T)``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    vx, vy, vz = v[0], v[1], v[2]
    udotv = x * vx + y * vy + z * vz
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    s = 2.0 * sign * w
    t = 2.0 * sign
    D = np.empty((3, 4))
    D[0, 0] = t * cx
    D[0, 1] = 2.0 * (udotv - x * vx)
    D[0, 2] = 2.0 * (x * vy - 2.0 * vx * y) + s * vz
    D[0, 3] = 2.0 * (x * vz - 2.0 * vx * z) - s * vy
    D[1, 0] = t * cy
    D[1, 1] = 2.0 * (y * vx - 2.0 * vy * x) - s * vz
    D[1, 2] = 2.0 * (udotv - y * vy)
    D[1, 3] = 2.0 * (y * vz - 2.0 * vy * z) + s * vx
    D[2, 0] = t * cz
    D[2, 1] = 2.0 * (z * vx - 2.0 * vz * x) + s * vy
    D[2, 2] = 2.0 * (z * vy - 2.0 * vz * y) - s * vx
    D[2, 3] = 2.0 * (udotv - z * vz)
    return D


@compiled
def quat_rate(q: FloatArray) -> FloatArray:
    """``W(q)`` (4, 3) with ``S(omega) q = W(q) omega = q (x) [0, omega]`` (paper eq. 28)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    W = np.empty((4, 3))
    W[0, 0], W[0, 1], W[0, 2] = -x, -y, -z
    W[1, 0], W[1, 1], W[1, 2] = w, -z, y
    W[2, 0], W[2, 1], W[2, 2] = z, w, -x
    W[3, 0], W[3, 1], W[3, 2] = -y, x, w
    return W


# --- Jacobian blocks --------------------------------------------------------------------------


@compiled
def _set_skew(F: FloatArray, row: int, col: int, a0: float, a1: float, a2: float) -> None:
    """``F[row:row+3, col:col+3] = S(a)`` (``S(a) b = a x b``)."""
    F[row, col], F[row, col + 1], F[row, col + 2] = 0.0, -a2, a1
    F[row + 1, col], F[row + 1, col + 1], F[row + 1, col + 2] = a2, 0.0, -a0
    F[row + 2, col], F[row + 2, col + 1], F[row + 2, col + 2] = -a1, a0, 0.0


@compiled
def _set_identity_minus_skew(
    F: FloatArray, row: int, col: int, a0: float, a1: float, a2: float
) -> None:
    """``F[row:row+3, col:col+3] = I - S(a)``."""
    _set_skew(F, row, col, -a0, -a1, -a2)
    for i in range(3):
        F[row + i, col + i] = 1.0


@compiled
def _set_quaternion_step(
    F: FloatArray, row: int, col: int, q: FloatArray, omega: FloatArray, h: float
) -> None:
    """Eq. 28 over ``h = T/2``, ``q`` at ``F``'s rows ``row:row+4`` and ``omega`` at its columns
    ``col:col+3``: ``dq'/dq = I + h S(omega)`` and ``dq'/domega = h W(q)``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    hx, hy, hz = h * omega[0], h * omega[1], h * omega[2]
    r = row
    F[r, r], F[r, r + 1], F[r, r + 2], F[r, r + 3] = 1.0, -hx, -hy, -hz
    F[r + 1, r], F[r + 1, r + 1], F[r + 1, r + 2], F[r + 1, r + 3] = hx, 1.0, hz, -hy
    F[r + 2, r], F[r + 2, r + 1], F[r + 2, r + 2], F[r + 2, r + 3] = hy, -hz, 1.0, hx
    F[r + 3, r], F[r + 3, r + 1], F[r + 3, r + 2], F[r + 3, r + 3] = hz, hy, -hx, 1.0
    F[r, col], F[r, col + 1], F[r, col + 2] = -h * x, -h * y, -h * z
    F[r + 1, col], F[r + 1, col + 1], F[r + 1, col + 2] = h * w, -h * z, h * y
    F[r + 2, col], F[r + 2, col + 1], F[r + 2, col + 2] = h * z, h * w, -h * x
    F[r + 3, col], F[r + 3, col + 1], F[r + 3, col + 2] = -h * y, h * x, h * w


@compiled
def _quaternion_step(q: FloatArray, omega: FloatArray, h: float) -> FloatArray:
    """``q + h S(omega) q`` (eq. 28 over ``h = T/2``), not normalised."""
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    wx, wy, wz = omega[0], omega[1], omega[2]
    out = np.empty(4)
    out[0] = qw + h * (-qx * wx - qy * wy - qz * wz)
    out[1] = qx + h * (qw * wx - qz * wy + qy * wz)
    out[2] = qy + h * (qz * wx + qw * wy - qx * wz)
    out[3] = qz + h * (-qy * wx + qx * wy + qw * wz)
    return out


# --- process models ---------------------------------------------------------------------------


@compiled
def _pose_step(
    x: FloatArray, x_next: FloatArray, F: FloatArray, dt: float, q: int, v: int, omega: int
) -> None:
    """The kinematics both models share (eqs. 24a, 29a, 29d), ``p_n`` at ``0:3``:
    ``p' = p + T R(q) v_b`` and ``q' = q + T/2 S(omega_b) q`` into ``x_next``, and
    ``dp/dv = T R``, ``dp/dq = T d(R v)/dq``, ``dq/dq = I + T/2 S(omega)``,
    ``dq/domega = T/2 W(q)`` into ``F``."""
    q_nb, v_b, omega_b = x[q : q + 4], x[v : v + 3], x[omega : omega + 3]
    R = rotation(q_nb)
    D = d_rotate(q_nb, v_b, 1.0)
    for i in range(3):
        x_next[i] = x[i] + dt * (R[i, 0] * v_b[0] + R[i, 1] * v_b[1] + R[i, 2] * v_b[2])
        for j in range(3):
            F[i, v + j] = dt * R[i, j]
        for j in range(4):
            F[i, q + j] = dt * D[i, j]
    x_next[q : q + 4] = _quaternion_step(q_nb, omega_b, 0.5 * dt)
    _set_quaternion_step(F, q, omega, q_nb, omega_b, 0.5 * dt)


@compiled
def kinematic_step(x: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Eq. 29 over ``dt`` s and its Jacobian ``F`` (see :class:`KinematicModel.step`)."""
    v, a, omega = x[3:6], x[6:9], x[13:16]
    vx, vy, vz = v[0], v[1], v[2]
    ax, ay, az = a[0], a[1], a[2]
    wx, wy, wz = omega[0], omega[1], omega[2]
    x_next = x.copy()
    F = np.eye(x.shape[0])
    _pose_step(x, x_next, F, dt, 9, 3, 13)
    x_next[3] = vx + dt * (ax - (wy * vz - wz * vy))
    x_next[4] = vy + dt * (ay - (wz * vx - wx * vz))
    x_next[5] = vz + dt * (az - (wx * vy - wy * vx))
    x_next[6] = ax - dt * (wy * az - wz * ay)
    x_next[7] = ay - dt * (wz * ax - wx * az)
    x_next[8] = az - dt * (wx * ay - wy * ax)
    for i in range(3):
        F[3 + i, 6 + i] = dt
    _set_identity_minus_skew(F, 3, 3, dt * wx, dt * wy, dt * wz)
    _set_skew(F, 3, 13, dt * vx, dt * vy, dt * vz)
    _set_identity_minus_skew(F, 6, 6, dt * wx, dt * wy, dt * wz)
    _set_skew(F, 6, 13, dt * ax, dt * ay, dt * az)
    return x_next, F


@compiled
def hydrodynamic_step(
    x: FloatArray,
    dt: float,
    nu_dot: FloatArray,
    D_nudot_nu: FloatArray,
    D_nudot_q: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Eq. 24 over ``dt`` s with ``nu_dot`` and its Jacobians at ``x`` (see
    :class:`HydrodynamicProcess.step`): the next state and ``F``."""
    v, omega = x[7:10], x[10:13]
    vx, vy, vz = v[0], v[1], v[2]
    wx, wy, wz = omega[0], omega[1], omega[2]
    x_next = x.copy()
    F = np.eye(x.shape[0])
    _pose_step(x, x_next, F, dt, 3, 7, 10)
    for i in range(6):
        x_next[7 + i] = x[7 + i] + dt * nu_dot[i]
        x_next[16 + i - 3] = nu_dot[i]  # a_b (13:16) and alpha_b (16:19)
    x_next[13] += wy * vz - wz * vy
    x_next[14] += wz * vx - wx * vz
    x_next[15] += wx * vy - wy * vx
    for i in range(13, 19):
        F[i, i] = 0.0
    # d(omega x v)/dv = S(omega), d(omega x v)/domega = -S(v), in the a_b rows
    _set_skew(F, 13, 7, wx, wy, wz)
    _set_skew(F, 13, 10, -vx, -vy, -vz)
    # rows [nu, acc], columns [q, nu]: T d nu_dot and d nu_dot on top of the blocks above
    for i in range(6):
        for j in range(4):
            F[7 + i, 3 + j] += dt * D_nudot_q[i, j]
            F[13 + i, 3 + j] += D_nudot_q[i, j]
        for j in range(6):
            F[7 + i, 7 + j] += dt * D_nudot_nu[i, j]
            F[13 + i, 7 + j] += D_nudot_nu[i, j]
    return x_next, F


@compiled
def _normalise_quaternion(x: FloatArray, q: int) -> tuple[FloatArray, float]:
    """Normalise ``x[q:q+4]`` in place; return ``q_hat`` and the norm it had."""
    norm = math.sqrt(x[q] * x[q] + x[q + 1] * x[q + 1] + x[q + 2] * x[q + 2] + x[q + 3] * x[q + 3])
    q_hat = x[q : q + 4] / norm
    x[q : q + 4] = q_hat
    return q_hat, norm


@compiled
def _project_rows(M: FloatArray, q_hat: FloatArray, norm: float, q: int) -> None:
    """``M[q:q+4, :] = J M[q:q+4, :]`` in place, ``J = (I - q_hat q_hat^T) / |q|``."""
    n = M.shape[1]
    radial = np.zeros(n)  # q_hat^T M_q
    for i in range(4):
        for j in range(n):
            radial[j] += q_hat[i] * M[q + i, j]
    for i in range(4):
        for j in range(n):
            M[q + i, j] = (M[q + i, j] - q_hat[i] * radial[j]) / norm


@compiled
def propagate(x: FloatArray, F: FloatArray, P: FloatArray, Q: FloatArray, q: int) -> FloatArray:
    """Normalise the quaternion of ``x`` (at ``q:q+4``) and map ``F``'s quaternion rows through
    the normalisation's Jacobian ``J = (I - q_hat q_hat^T) / |q|``, both in place; return
    ``F P F^T + Q``."""
    q_hat, norm = _normalise_quaternion(x, q)
    _project_rows(F, q_hat, norm, q)
    P_next: FloatArray = np.dot(np.dot(F, P), F.T)
    P_next += Q
    return P_next


@compiled
def normalise(x: FloatArray, P: FloatArray, q: int) -> None:
    """Normalise the quaternion of ``x`` (at ``q:q+4``) and map ``P`` to ``J P J^T``, in place."""
    q_hat, norm = _normalise_quaternion(x, q)
    _project_rows(P, q_hat, norm, q)
    P_T = P.T.copy()
    _project_rows(P_T, q_hat, norm, q)
    P[:, :] = P_T.T


@compiled
def rts_step(
    x_post: FloatArray,
    P_post: FloatArray,
    x_pred_next: FloatArray,
    P_pred_next: FloatArray,
    F_next: FloatArray,
    x_smooth_next: FloatArray,
    P_smooth_next: FloatArray,
    q: int,
) -> tuple[FloatArray, FloatArray]:
    """One backward RTS step (see :mod:`smoother.ekf.rts`): ``C = P_k|k F^T (P_k+1|k +
    e e^T)^-1``, ``x = x_k|k + C (x_k+1|N - x_k+1|k)``, ``P = P_k|k + C (P_k+1|N -
    P_k+1|k) C^T`` (symmetrised), then normalised. Raises numpy's ``LinAlgError`` when the
    predicted covariance is singular."""
    A = P_pred_next.copy()
    for i in range(4):
        for j in range(4):
            A[q + i, q + j] += x_pred_next[q + i] * x_pred_next[q + j]
    C = np.linalg.solve(A, np.dot(F_next, P_post)).T.copy()
    x = x_post + np.dot(C, x_smooth_next - x_pred_next)
    P = P_post + np.dot(np.dot(C, P_smooth_next - P_pred_next), C.T)
    P = 0.5 * (P + P.T)
    normalise(x, P, q)
    return x, P


# --- measurement predictions ------------------------------------------------------------------


@compiled
def accelerometer_prediction(
    x: FloatArray,
    H_constant: FloatArray,
    R_imu_b: FloatArray,
    t_b_imu: FloatArray,
    gravity: float,
    slots: IntArray,
) -> tuple[FloatArray, FloatArray]:
    """Eq. 32: ``h(x)`` (3,) and ``H`` (3, n).

    ``slots``: the starts of ``a_b, q, omega_b, alpha_b, b_a_imu`` in ``x`` (-1: not in the
    state); ``H_constant`` holds the state-independent columns (``a_b``, ``alpha_b``,
    ``b_a_imu``). With ``z_b = R_bn e_3`` the gravity term is ``-g z_b``; the centripetal
    term ``omega x (omega x r) = omega (omega.r) - r |omega|^2`` has
    ``d/domega = omega r^T + (omega.r) I - 2 r omega^T``.
    """
    a, q, omega, alpha, b_a = slots[0], slots[1], slots[2], slots[3], slots[4]
    w, qx, qy, qz = x[q], x[q + 1], x[q + 2], x[q + 3]
    o = x[omega : omega + 3]
    r = t_b_imu
    g = gravity
    g2 = 2.0 * g
    o_r = o[0] * r[0] + o[1] * r[1] + o[2] * r[2]
    o_o = o[0] * o[0] + o[1] * o[1] + o[2] * o[2]
    z = np.empty(3)
    z[0] = 2.0 * (qx * qz - w * qy)
    z[1] = 2.0 * (qy * qz + w * qx)
    z[2] = 1.0 - 2.0 * (qx * qx + qy * qy)
    # columns: f_b | d f_b / dq (4) | d f_b / domega (3), in body axes
    M = np.empty((3, 8))
    for i in range(3):
        M[i, 0] = x[a + i] - g * z[i] + o[i] * o_r - r[i] * o_o
        for j in range(3):
            M[i, 5 + j] = o[i] * r[j] - 2.0 * r[i] * o[j]
        M[i, 5 + i] += o_r
    M[0, 1], M[0, 2], M[0, 3], M[0, 4] = g2 * qy, -g2 * qz, g2 * w, -g2 * qx
    M[1, 1], M[1, 2], M[1, 3], M[1, 4] = -g2 * qx, -g2 * w, -g2 * qz, -g2 * qy
    M[2, 1], M[2, 2], M[2, 3], M[2, 4] = 0.0, 2.0 * g2 * qx, 2.0 * g2 * qy, 0.0
    out = np.dot(R_imu_b, M)
    h = out[:, 0].copy()
    H = H_constant.copy()
    for i in range(3):
        for j in range(4):
            H[i, q + j] = out[i, 1 + j]
        for j in range(3):
            H[i, omega + j] = out[i, 5 + j]
        if alpha >= 0:
            for j in range(3):
                h[i] += H_constant[i, alpha + j] * x[alpha + j]
        if b_a >= 0:
            h[i] += x[b_a + i]
    return h, H


@compiled
def magnetometer_prediction(
    x: FloatArray, R_mag_b: FloatArray, m_hat_n: FloatArray, q: int
) -> tuple[FloatArray, FloatArray]:
    """Eq. 34 with the unit field: ``h = R_mag_b R(q)^T m_hat_n`` (3,) and ``H`` (3, n)."""
    q_nb = x[q : q + 4]
    M = np.empty((3, 5))
    M[:, 0] = rotate(q_nb, m_hat_n, -1.0)
    M[:, 1:5] = d_rotate(q_nb, m_hat_n, -1.0)
    out = np.dot(R_mag_b, M)
    H = np.zeros((3, x.shape[0]))
    H[:, q : q + 4] = out[:, 1:5]
    return out[:, 0].copy(), H


@compiled
def depth_prediction(
    x: FloatArray, t_b_depth: FloatArray, p: int, q: int
) -> tuple[FloatArray, FloatArray]:
    """Depth of the sensor, ``h = p_z + e_3^T R(q) t_b_depth`` (1,), and ``H`` (1, n)."""
    w, qx, qy, qz = x[q], x[q + 1], x[q + 2], x[q + 3]
    t0, t1, t2 = t_b_depth[0], t_b_depth[1], t_b_depth[2]
    h = np.empty(1)
    # third row of R(q): [2(xz - wy), 2(yz + wx), 1 - 2(x^2 + y^2)]
    h[0] = x[p + 2] + (
        2.0 * (qx * qz - w * qy) * t0
        + 2.0 * (qy * qz + w * qx) * t1
        + (1.0 - 2.0 * (qx * qx + qy * qy)) * t2
    )
    H = np.zeros((1, x.shape[0]))
    H[0, p + 2] = 1.0
    H[0, q] = 2.0 * (-qy * t0 + qx * t1)
    H[0, q + 1] = 2.0 * (qz * t0 + w * t1 - 2.0 * qx * t2)
    H[0, q + 2] = 2.0 * (-w * t0 + qz * t1 - 2.0 * qy * t2)
    H[0, q + 3] = 2.0 * (qx * t0 + qy * t1)
    return h, H


# --- outputs --------------------------------------------------------------------------------


@compiled
def output_moments(
    x: FloatArray, P: FloatArray, v: int, q: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``v_n = R_nb v_b`` (3,), its covariance (3, 3) and that of the body attitude error
    ``dtheta_b`` (3, 3), from ``v_b`` at ``x[v:v+3]`` and ``q_nb_wxyz`` at ``x[q:q+4]``.

    ``d v_n = R_nb d v_b + d(R v_b)/dq d q`` and ``dtheta_b = 2 W(q)^T d q`` with ``W(q)``
    of :func:`quat_rate`.
    """
    q_nb = x[q : q + 4]
    v_b = x[v : v + 3]
    R = rotation(q_nb)
    J = np.empty((3, 7))
    J[:, 0:3] = R
    J[:, 3:7] = d_rotate(q_nb, v_b, 1.0)
    index = np.empty(7, dtype=np.int64)
    for i in range(3):
        index[i] = v + i
    for i in range(4):
        index[3 + i] = q + i
    P_vq = P[index][:, index]
    W = quat_rate(q_nb)
    cov_v_n = np.dot(np.dot(J, P_vq), J.T)
    cov_theta_b = 4.0 * np.dot(np.dot(W.T, P_vq[3:7, 3:7].copy()), W)
    return np.dot(R, v_b.copy()), cov_v_n, cov_theta_b


# --- measurement update -----------------------------------------------------------------------


@compiled
def _cholesky(S: FloatArray) -> tuple[FloatArray, bool]:
    """Lower ``L`` with ``L L^T = S`` and whether ``S`` is positive definite."""
    m = S.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        d = S[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return L, False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, m):
            s = S[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    return L, True


@compiled
def _cholesky_solve(L: FloatArray, B: FloatArray) -> FloatArray:
    """``S^-1 B`` for ``S = L L^T`` and ``B`` (m, k): ``L Y = B``, then ``L^T X = Y``."""
    m, k = B.shape
    X = B.copy()
    for i in range(m):
        for j in range(i):
            f = L[i, j]
            for c in range(k):
                X[i, c] -= f * X[j, c]
        d = L[i, i]
        for c in range(k):
            X[i, c] /= d
    for i in range(m - 1, -1, -1):
        for j in range(i + 1, m):
            f = L[j, i]
            for c in range(k):
                X[i, c] -= f * X[j, c]
        d = L[i, i]
        for c in range(k):
            X[i, c] /= d
    return X


@compiled
def stacked_update(
    x: FloatArray,
    P: FloatArray,
    H: FloatArray,
    r: FloatArray,
    R: FloatArray,
    bounds: IntArray,
    gates: FloatArray,
    joseph: bool,
    q: int,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, BoolArray, bool]:
    """Eq. 37 for stacked blocks (rows ``bounds[b]:bounds[b+1]``) with per-block gating.

    Returns ``(x_post, P_post, sigma, nis, accepted, ok)``: ``sigma = sqrt(diag(S))`` and
    ``NIS_b = r_b^T S_bb^-1 r_b`` of every block; a block is fused when its NIS is at most
    its gate (``inf``: no gate). ``ok`` is false when an innovation covariance is not
    positive definite; with ``ok`` false, or no block accepted, ``x_post`` and ``P_post``
    are the prior. The covariance is written in Joseph form
    ``(I - K H) P (I - K H)^T + K R K^T`` (``joseph``) or as ``P - K H P``, then
    symmetrised; the quaternion (at ``q:q+4``) of ``x_post`` is normalised.
    """
    m, n = H.shape
    blocks = bounds.shape[0] - 1
    HP = np.dot(H, P)
    S = np.dot(HP, H.T)
    S += R
    sigma = np.sqrt(np.diag(S))
    nis = np.zeros(blocks)
    accepted = np.zeros(blocks, dtype=np.bool_)
    used = 0
    for b in range(blocks):
        lo, hi = bounds[b], bounds[b + 1]
        L, ok = _cholesky(S[lo:hi, lo:hi])
        if not ok:
            return x, P, sigma, nis, accepted, False
        w = _cholesky_solve(L, r[lo:hi].copy().reshape(hi - lo, 1))
        value = 0.0
        for i in range(hi - lo):
            value += r[lo + i] * w[i, 0]
        nis[b] = value
        accepted[b] = value <= gates[b]
        if accepted[b]:
            used += hi - lo
    if used == 0:
        return x, P, sigma, nis, accepted, True
    if used == m:
        H_u, HP_u, r_u, S_u, R_u = H, HP, r, S, R
    else:
        rows = np.empty(used, dtype=np.int64)
        k = 0
        for b in range(blocks):
            if accepted[b]:
                for i in range(bounds[b], bounds[b + 1]):
                    rows[k] = i
                    k += 1
        H_u, HP_u, r_u = H[rows], HP[rows], r[rows]
        S_u, R_u = S[rows][:, rows], R[rows][:, rows]
    L, ok = _cholesky(S_u)
    if not ok:
        return x, P, sigma, nis, accepted, False
    K_T = _cholesky_solve(L, HP_u)  # K^T = S^-1 H P
    x_post = x + np.dot(r_u, K_T)
    K = K_T.T.copy()
    if joseph:
        A = -np.dot(K, H_u)
        for i in range(n):
            A[i, i] += 1.0
        P_update = np.dot(np.dot(A, P), A.T)
        P_update += np.dot(np.dot(K, R_u), K_T)
    else:
        P_update = P - np.dot(K, HP_u)
    P_post = 0.5 * (P_update + P_update.T)
    _normalise_quaternion(x_post, q)
    return x_post, P_post, sigma, nis, accepted, True
