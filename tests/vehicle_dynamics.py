"""Textbook forms of the vehicle model's terms, for the tests.

:class:`smoother.vehicle.HydrodynamicModel` evaluates ``nu_r_dot`` (eq. 8b)
without forming its terms; these build them separately from the model's
public fields (docs/vehicle-model.md), so the tests can check the model
against eq. 5b term by term:

- ``C(nu) = [[0, -S(a)], [-S(a), -S(b)]]``, ``a = M11 nu1 + M12 nu2``,
  ``b = M21 nu1 + M22 nu2`` from the symmetrised ``M`` (eqs. 11-12);
- ``D(nu) = diag(d_l + d_q |nu| (1 + k_s |v_r|)) + D_coupling`` (eqs. 16-18);
- ``g(q) = -[f_g + f_b; r_g x f_g + r_b x f_b]``, ``f_g = R_bn [0, 0, W]``,
  ``f_b = -R_bn [0, 0, B]`` (eqs. 13-15);
- the kinematics ``eta_dot = (R(q) v_b, 1/2 q (x) [0, omega_b])`` (eqs. 4, 8a),
  with the rotation polynomial of ``q`` as given;
- the body-origin acceleration ``a_b = v_r_dot + omega_b x v_r``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from smoother.quaternions import multiply
from smoother.rotations import quat_wxyz_to_R, skew
from smoother.vehicle import HydrodynamicModel
from tests.rotation_helpers import rotation_polynomial

FloatArray = NDArray[np.float64]


def coriolis_matrix(model: HydrodynamicModel, nu_r: FloatArray) -> FloatArray:
    """``C(nu_r)`` (6, 6) of eqs. 11-12."""
    M = 0.5 * (model.M + model.M.T)
    a = M[:3, :] @ nu_r
    b = M[3:, :] @ nu_r
    C = np.zeros((6, 6))
    C[:3, 3:] = -skew(a)
    C[3:, :3] = -skew(a)
    C[3:, 3:] = -skew(b)
    return C


def damping_matrix(model: HydrodynamicModel, nu_r: FloatArray) -> FloatArray:
    """``D(nu_r)`` (6, 6) of eqs. 16-18 with the mismatch's speed gain and coupling."""
    vehicle, mismatch = model.vehicle, model.mismatch
    scale = 1.0 + mismatch.quadratic_damping_speed_gain * float(np.linalg.norm(nu_r[:3]))
    diagonal = vehicle.linear_damping + vehicle.quadratic_damping * np.abs(nu_r) * scale
    result: FloatArray = np.diag(diagonal) + mismatch.linear_damping_coupling
    return result


def restoring_force(model: HydrodynamicModel, q_nb_wxyz: FloatArray) -> FloatArray:
    """``g(q)`` (6,) of eqs. 13-15 (N, N m): weight at the CG, buoyancy at the CB."""
    vehicle = model.vehicle
    R_bn = quat_wxyz_to_R(q_nb_wxyz).T
    f_g = R_bn @ np.array([0.0, 0.0, vehicle.weight])
    f_b = -R_bn @ np.array([0.0, 0.0, vehicle.buoyancy])
    moment = np.cross(vehicle.r_b_cg, f_g) + np.cross(vehicle.r_b_cb, f_b)
    return -np.concatenate([f_g + f_b, moment])


def eta_dot(q_nb_wxyz: FloatArray, nu: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(p_n_dot, q_dot) = (R(q) v_b, 1/2 q (x) [0, omega_b])`` (m/s, 1/s)."""
    p_dot: FloatArray = rotation_polynomial(q_nb_wxyz) @ nu[:3]
    q_dot: FloatArray = 0.5 * multiply(q_nb_wxyz, np.concatenate([[0.0], nu[3:]]))
    return p_dot, q_dot


def body_acceleration(nu_r: FloatArray, nu_r_dot: FloatArray) -> FloatArray:
    """``a_b = v_r_dot + omega_b x v_r`` (m/s^2): a constant current adds none."""
    result: FloatArray = nu_r_dot[:3] + np.cross(nu_r[3:], nu_r[:3])
    return result
