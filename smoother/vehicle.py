"""Six-degree-of-freedom hydrodynamic model of an underwater vehicle (paper section IV).

SNAME / Fossen form, body ``b`` = FRD (x forward, y starboard, z down), world
``n`` = local NED. The state is the pose ``eta = [p_n; q_nb_wxyz]`` and the
body velocity ``nu = [u, v, w, p, q, r]`` (m/s, rad/s). With a constant,
irrotational water current ``c_n`` (NED, m/s) the relative (through-water)
velocity is

    nu_r = nu - [R_bn c_n; 0]

and the dynamics are (Fossen 2011, property 8.1; paper eq. 5b with the
current taken out of the disturbance)

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(q) = tau              (eq. 5b)

which holds because a constant current does no work on the rigid body:
``M_RB nu_dot + C_RB(nu) nu = M_RB nu_r_dot + C_RB(nu_r) nu_r``. The model
therefore propagates ``nu_r``; the velocity over ground follows from
``v_b = v_r + R_bn c_n``, ``p_n_dot = R_nb v_r + c_n``, and the inertial
acceleration of the body origin is ``a_b = v_r_dot + omega_b x v_r`` (the
current adds none). With no current ``nu_r = nu``.

Terms:
- ``M = M_RB + M_A``: ``M_RB = [[m I, -m S(r_g)], [m S(r_g), I_o]]`` with
  ``I_o = I_cg - m S(r_g)^2`` (inertia about the body origin), ``M_A`` the
  configured 6x6 added mass (eq. 10 when diagonal).
- ``C(nu)``: eqs. 11-12 built from the symmetrised total ``M``; it is
  skew-symmetric, so ``nu^T C(nu) nu = 0``.
- ``D(nu) = diag(d_l) + diag(d_q |nu|)`` (eqs. 16-18), positive magnitudes.
- ``g(q) = -[f_g + f_b; r_g x f_g + r_b x f_b]`` with ``f_g = R_bn [0, 0, W]``
  at the CG ``r_g`` and ``f_b = -R_bn [0, 0, B]`` at the CB ``r_b`` (eqs. 13-15
  generalised to a non-neutral vehicle with both centres off the origin). In
  SNAME ``g`` sits on the left-hand side, hence the minus sign.

The paper's prose puts ``v`` to port and ``w`` upwards, which contradicts the
SNAME notation its equations use (``R_be [0, 0, m g]`` is gravity along +z, i.e.
down); hydronav follows SNAME: FRD. Eq. 15 prints the moment row as
``g2,B + g2,B``; it is ``g2,G + g2,B`` (``g2,G = 0`` for a CG at the origin).

The restoring term evaluates the rotation polynomial of
:func:`smoother.rotations.quat_wxyz_to_R` *without* normalising ``q``, so that
its analytic Jacobian (:meth:`HydrodynamicModel.nu_dot_and_jacobians`) is the
exact derivative of what is evaluated; for a unit ``q`` it is the rotation.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from smoother.compiled import compiled
from smoother.config.model import Vehicle
from smoother.errors import ConfigError, ScenarioError
from smoother.rotations import skew
from smoother.thrusters import ThrusterBank

FloatArray = NDArray[np.float64]

_SYMMETRY_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Mismatch:
    """Effects a truth vehicle has and the navigation model lacks (all off by default).

    - ``added_mass_offdiag``: symmetric 6x6 with zero diagonal, added to ``M_A``
      (SI: kg, kg m, kg m^2).
    - ``linear_damping_coupling``: 6x6 added to ``D`` (N s/m, N s, N m s).
    - ``quadratic_damping_speed_gain`` ``k_s`` (s/m): every quadratic damping term
      is scaled by ``1 + k_s |v_r|`` with ``|v_r|`` the translational speed
      through the water.
    - ``thrust_loss_per_speed`` ``k_t`` (s/m): thruster ``i``'s force is scaled by
      ``max(0, 1 - k_t max(0, d_i . v_r))`` (inflow along the thrust axis).
    - ``thruster_time_constant`` (s): replaces every thruster's time constant.
    """

    added_mass_offdiag: FloatArray = field(default_factory=lambda: np.zeros((6, 6)))
    linear_damping_coupling: FloatArray = field(default_factory=lambda: np.zeros((6, 6)))
    quadratic_damping_speed_gain: float = 0.0
    thrust_loss_per_speed: float = 0.0
    thruster_time_constant: float | None = None

    def __post_init__(self) -> None:
        added = np.asarray(self.added_mass_offdiag, dtype=float)
        coupling = np.asarray(self.linear_damping_coupling, dtype=float)
        if added.shape != (6, 6) or coupling.shape != (6, 6):
            raise ScenarioError(
                "mismatch: added_mass_offdiag and linear_damping_coupling must be 6x6"
            )
        if not np.allclose(added, added.T, atol=_SYMMETRY_TOLERANCE) or np.any(np.diag(added)):
            raise ScenarioError(
                "mismatch: added_mass_offdiag must be symmetric with a zero diagonal"
            )
        if self.quadratic_damping_speed_gain < 0.0 or self.thrust_loss_per_speed < 0.0:
            raise ScenarioError(
                "mismatch: quadratic_damping_speed_gain and thrust_loss_per_speed must be >= 0"
            )
        if self.thruster_time_constant is not None and self.thruster_time_constant < 0.0:
            raise ScenarioError("mismatch: thruster_time_constant must be >= 0 s")


class NuDotLinearisation(NamedTuple):
    """``nu_r_dot`` (eq. 8b) and its partial derivatives at one point, computed together."""

    nu_dot: FloatArray  # (6,), m/s^2 and rad/s^2
    D_nudot_nu: FloatArray  # (6, 6), d nu_r_dot / d nu_r
    D_nudot_q: FloatArray  # (6, 4), d nu_r_dot / d q_nb_wxyz (un-normalised)


class HydrodynamicModel:
    """``M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r + g(q) = tau`` for one vehicle.

    Without a :class:`Mismatch` it is the navigation model; with one, a truth
    vehicle for simulation. ``thrusters`` carries the mismatch's time constant
    when it sets one.
    """

    def __init__(self, vehicle: Vehicle, mismatch: Mismatch | None = None) -> None:
        _validate_vehicle(vehicle)
        self.vehicle: Vehicle = vehicle
        self.mismatch: Mismatch = mismatch if mismatch is not None else Mismatch()
        thrusters = vehicle.thrusters
        if self.mismatch.thruster_time_constant is not None:
            thrusters = tuple(
                dataclasses.replace(t, time_constant=self.mismatch.thruster_time_constant)
                for t in thrusters
            )
        self.thrusters: ThrusterBank = ThrusterBank(thrusters)

        r_g = np.asarray(vehicle.r_b_cg, dtype=float)
        r_b = np.asarray(vehicle.r_b_cb, dtype=float)
        self.M_RB: FloatArray = rigid_body_mass_matrix(
            vehicle.mass, np.asarray(vehicle.inertia_cg, dtype=float), r_g
        )
        self.M_A: FloatArray = np.asarray(vehicle.added_mass, dtype=float) + np.asarray(
            self.mismatch.added_mass_offdiag, dtype=float
        )
        self.M: FloatArray = self.M_RB + self.M_A
        M_sym = 0.5 * (self.M + self.M.T)
        if np.linalg.eigvalsh(M_sym)[0] <= 0.0:
            raise ConfigError(
                f"vehicle {vehicle.name!r}: mass plus added mass is not positive definite; "
                "check mass, inertia_cg and added_mass"
            )
        self.M_inv: FloatArray = np.linalg.inv(self.M)
        self._M_sym = M_sym
        self._M_top = M_sym[:3, :]  # [M11 M12]
        self._M_bottom = M_sym[3:, :]  # [M21 M22]

        self._linear = np.asarray(vehicle.linear_damping, dtype=float)
        self._quadratic = np.asarray(vehicle.quadratic_damping, dtype=float)
        self._coupling = np.asarray(self.mismatch.linear_damping_coupling, dtype=float)
        self._speed_gain = float(self.mismatch.quadratic_damping_speed_gain)
        linear_total = np.diag(self._linear) + self._coupling
        if np.linalg.eigvalsh(0.5 * (linear_total + linear_total.T))[0] < -_SYMMETRY_TOLERANCE:
            raise ScenarioError(
                "mismatch: linear_damping_coupling makes the linear damping add energy; "
                "reduce it until diag(linear_damping) + coupling is positive semi-definite"
            )

        # g(q) = -G z_b(q), z_b = R_bn [0, 0, 1]: G = [(W - B) I; W S(r_g) - B S(r_b)].
        weight, buoyancy = vehicle.weight, vehicle.buoyancy
        self._G = np.vstack(
            [(weight - buoyancy) * np.eye(3), weight * skew(r_g) - buoyancy * skew(r_b)]
        )
        self._M_inv_G = self.M_inv @ self._G
        # constant pieces of nu_dot_and_jacobians: M^-1 d(C(nu) nu)/d nu along each unit nu_k
        self._M_inv_coriolis_rate = np.stack(
            [(self.M_inv @ self._coriolis_force_jacobian(e)).ravel() for e in np.eye(6)]
        )
        self._M_inv_linear_damping = self.M_inv @ (np.diag(self._linear) + self._coupling)

    @property
    def restoring_matrix(self) -> FloatArray:
        """``G`` (6, 3) of ``g(q) = -G z_b(q)``, ``z_b = R_bn e_3``: N and N m per unit of
        ``z_b``."""
        return self._G

    def thrust_tau(self, forces: FloatArray, nu_r: FloatArray) -> FloatArray:
        """Generalised thrust (6,) of thruster forces (n,) (N) at relative velocity ``nu_r``.

        Applies the mismatch's thrust loss ``max(0, 1 - k_t max(0, d_i . v_r))`` per
        thruster; without it this is :meth:`ThrusterBank.tau`.
        """
        k_t = self.mismatch.thrust_loss_per_speed
        f = np.asarray(forces, dtype=float)
        if k_t > 0.0:
            inflow = np.maximum(0.0, self.thrusters.allocation_b[:3, :].T @ nu_r[:3])
            f = f * np.maximum(0.0, 1.0 - k_t * inflow)
        return self.thrusters.tau(f)

    def nu_dot(self, nu_r: FloatArray, q_nb_wxyz: FloatArray, tau: FloatArray) -> FloatArray:
        """``nu_r_dot = M^-1 (tau - C(nu_r) nu_r - D(nu_r) nu_r - g(q))`` (eq. 8b), (6,).

        m/s^2 and rad/s^2, body FRD. This is the derivative of the relative
        velocity; over ground ``v_b_dot = v_r_dot - omega_b x (R_bn c_n)``.
        """
        nu = np.asarray(nu_r, dtype=float)
        rhs = (
            np.asarray(tau, dtype=float)
            - self._coriolis_force(nu)
            - self._damping_diagonal(nu) * nu
            - self._coupling @ nu
            + self._G @ _down_b(q_nb_wxyz)
        )
        result: FloatArray = self.M_inv @ rhs
        return result

    def nu_dot_and_jacobians(
        self, nu_r: FloatArray, q_nb_wxyz: FloatArray, tau: FloatArray
    ) -> NuDotLinearisation:
        """:meth:`nu_dot` with ``d nu_r_dot / d nu_r`` and ``d nu_r_dot / d q_wxyz`` (analytic).

        ``d(C(nu) nu)/d nu = [[S(nu2) A - S(a) E2], [S(nu1) A - S(a) E1 + S(nu2) B - S(b) E2]]``
        with ``A = [M11 M12]``, ``B = [M21 M22]``, ``E1 = [I 0]``, ``E2 = [0 I]``; it is
        linear in ``nu``, so ``M^-1 d(C(nu) nu)/d nu = sum_k nu_k T_k`` with constant
        ``T_k`` built once. ``d(D(nu) nu)/d nu = diag(d_l + 2 d_q |nu| s) + D_coupling``
        with ``s = 1 + k_s |v_r|`` (``d(|x| x)/dx = 2 |x|``, one-sided at 0), plus the
        speed gain's ``d_q |nu| nu k_s v_r^T / |v_r|`` (left out at ``v_r = 0``).
        ``d g/d q = -G dz_b/dq`` with ``z_b = R_bn e_3``, ``dz_b/dq`` the third row of
        ``d R(q)/d q`` for the four components of ``q`` as given (not normalised).
        ``tau`` enters linearly: ``d nu_r_dot / d tau = M_inv``. Compiled
        (:mod:`smoother.compiled`): a filter evaluates it at every step.
        """
        nu_dot, D_nudot_nu, D_nudot_q = _nu_dot_linearisation(
            np.asarray(nu_r, dtype=float),
            np.asarray(q_nb_wxyz, dtype=float),
            np.asarray(tau, dtype=float),
            self._M_sym,
            self.M_inv,
            self._M_inv_G,
            self._linear,
            self._quadratic,
            self._coupling,
            self._speed_gain,
            self._M_inv_coriolis_rate,
            self._M_inv_linear_damping,
        )
        return NuDotLinearisation(nu_dot=nu_dot, D_nudot_nu=D_nudot_nu, D_nudot_q=D_nudot_q)

    def _damping_diagonal(self, nu: FloatArray) -> FloatArray:
        scale = 1.0 + self._speed_gain * _norm3(nu)
        result: FloatArray = self._linear + self._quadratic * np.abs(nu) * scale
        return result

    def _coriolis_force(self, nu: FloatArray) -> FloatArray:
        """``C(nu) nu = [nu2 x a; nu1 x a + nu2 x b]`` without forming ``C``."""
        a = self._M_top @ nu
        b = self._M_bottom @ nu
        v, w = nu[:3], nu[3:]
        return np.concatenate([_cross(w, a), _cross(v, a) + _cross(w, b)])

    def _coriolis_force_jacobian(self, nu: FloatArray) -> FloatArray:
        a = self._M_top @ nu
        b = self._M_bottom @ nu
        S_v, S_w, S_a, S_b = skew(nu[:3]), skew(nu[3:]), skew(a), skew(b)
        J = np.empty((6, 6))
        J[:3, :] = S_w @ self._M_top
        J[:3, 3:] -= S_a
        J[3:, :] = S_v @ self._M_top + S_w @ self._M_bottom
        J[3:, :3] -= S_a
        J[3:, 3:] -= S_b
        return J


def rigid_body_mass_matrix(mass: float, inertia_cg: FloatArray, r_b_cg: FloatArray) -> FloatArray:
    """Fossen's ``M_RB = [[m I, -m S(r_g)], [m S(r_g), I_cg - m S(r_g)^2]]`` about the origin."""
    S_g = skew(r_b_cg)
    return np.block([[mass * np.eye(3), -mass * S_g], [mass * S_g, inertia_cg - mass * S_g @ S_g]])


def _down_b(q_wxyz: FloatArray) -> FloatArray:
    """``z_b = R_bn [0, 0, 1]``: the third row of the rotation polynomial at ``q``."""
    w, x, y, z = q_wxyz
    return np.array([2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)])


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _norm3(nu: FloatArray) -> float:
    return float(np.sqrt(nu[0] * nu[0] + nu[1] * nu[1] + nu[2] * nu[2]))


def _validate_vehicle(vehicle: Vehicle) -> None:
    where = f"vehicle {vehicle.name!r}"
    shapes = {
        "inertia_cg": (vehicle.inertia_cg, (3, 3)),
        "r_b_cg": (vehicle.r_b_cg, (3,)),
        "r_b_cb": (vehicle.r_b_cb, (3,)),
        "added_mass": (vehicle.added_mass, (6, 6)),
        "linear_damping": (vehicle.linear_damping, (6,)),
        "quadratic_damping": (vehicle.quadratic_damping, (6,)),
    }
    for key, (value, shape) in shapes.items():
        if np.shape(value) != shape:
            raise ConfigError(f"{where}: {key} must have shape {shape}, got {np.shape(value)}")
    if vehicle.mass <= 0.0 or vehicle.displaced_volume < 0.0:
        raise ConfigError(f"{where}: mass must be > 0 kg and displaced_volume >= 0 m^3")
    if vehicle.gravity <= 0.0 or vehicle.water_density <= 0.0:
        raise ConfigError(f"{where}: gravity and water_density must be positive")
    if np.any(np.asarray(vehicle.linear_damping) < 0.0) or np.any(
        np.asarray(vehicle.quadratic_damping) < 0.0
    ):
        raise ConfigError(
            f"{where}: linear_damping and quadratic_damping are positive magnitudes "
            "(-X_u, -X_u|u|, ...); make every entry >= 0"
        )


@compiled
def _nu_dot_linearisation(  # noqa: PLR0917 (a numba kernel: positional arguments only)
    nu: FloatArray,
    q: FloatArray,
    tau: FloatArray,
    M_sym: FloatArray,
    M_inv: FloatArray,
    M_inv_G: FloatArray,
    linear: FloatArray,
    quadratic: FloatArray,
    coupling: FloatArray,
    speed_gain: float,
    M_inv_coriolis_rate: FloatArray,
    M_inv_linear_damping: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The arithmetic of :meth:`HydrodynamicModel.nu_dot_and_jacobians` (loops: the 6x6
    products are too small for BLAS to pay)."""
    v0, v1, v2, w0, w1, w2 = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    ab = np.zeros(6)
    for i in range(6):
        for j in range(6):
            ab[i] += M_sym[i, j] * nu[j]
    a0, a1, a2, b0, b1, b2 = ab[0], ab[1], ab[2], ab[3], ab[4], ab[5]
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    # C(nu) nu = [w x a; v x a + w x b]
    coriolis = np.empty(6)
    coriolis[0] = w1 * a2 - w2 * a1
    coriolis[1] = w2 * a0 - w0 * a2
    coriolis[2] = w0 * a1 - w1 * a0
    coriolis[3] = v1 * a2 - v2 * a1 + w1 * b2 - w2 * b1
    coriolis[4] = v2 * a0 - v0 * a2 + w2 * b0 - w0 * b2
    coriolis[5] = v0 * a1 - v1 * a0 + w0 * b1 - w1 * b0
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    scale = 1.0 + speed_gain * speed
    down_b = np.empty(3)
    down_b[0] = 2.0 * (qx * qz - qw * qy)
    down_b[1] = 2.0 * (qy * qz + qw * qx)
    down_b[2] = 1.0 - 2.0 * (qx * qx + qy * qy)
    quadratic_abs = np.empty(6)
    rhs = np.empty(6)
    for i in range(6):
        quadratic_abs[i] = quadratic[i] * abs(nu[i])
        rhs[i] = tau[i] - coriolis[i] - (linear[i] + quadratic_abs[i] * scale) * nu[i]
        for j in range(6):
            rhs[i] -= coupling[i, j] * nu[j]
    nu_dot = np.zeros(6)
    damping = np.zeros(6)  # M^-1 (d_q |nu| nu), for the speed gain
    # -M^-1 (d(C nu)/d nu + D_coupling + diag(d_l) + diag(2 d_q |nu| s)), with
    # M^-1 d(C nu)/d nu = sum_k nu_k T_k (the rows of M_inv_coriolis_rate)
    D_nudot_nu = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            nu_dot[i] += M_inv[i, j] * rhs[j]
            damping[i] += M_inv[i, j] * quadratic_abs[j] * nu[j]
            value = M_inv_linear_damping[i, j] + M_inv[i, j] * (2.0 * scale * quadratic_abs[j])
            for k in range(6):
                value += nu[k] * M_inv_coriolis_rate[k, 6 * i + j]
            D_nudot_nu[i, j] = -value
        for j in range(3):
            nu_dot[i] += M_inv_G[i, j] * down_b[j]
    if speed_gain > 0.0 and speed > 0.0:
        for i in range(6):
            for j in range(3):
                D_nudot_nu[i, j] -= damping[i] * speed_gain * nu[j] / speed
    # d z_b / d q: the third row of d R(q) / d q
    D_z_q = np.empty((3, 4))
    D_z_q[0, 0], D_z_q[0, 1], D_z_q[0, 2], D_z_q[0, 3] = -2.0 * qy, 2.0 * qz, -2.0 * qw, 2.0 * qx
    D_z_q[1, 0], D_z_q[1, 1], D_z_q[1, 2], D_z_q[1, 3] = 2.0 * qx, 2.0 * qw, 2.0 * qz, 2.0 * qy
    D_z_q[2, 0], D_z_q[2, 1], D_z_q[2, 2], D_z_q[2, 3] = 0.0, -4.0 * qx, -4.0 * qy, 0.0
    D_nudot_q = np.zeros((6, 4))
    for i in range(6):
        for j in range(4):
            for k in range(3):
                D_nudot_q[i, j] += M_inv_G[i, k] * D_z_q[k, j]
    return nu_dot, D_nudot_nu, D_nudot_q
