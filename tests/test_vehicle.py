"""Hydrodynamic model: mass, Coriolis, damping, restoring, Jacobians and simulated behaviour.

The model's terms are checked against their textbook forms (:mod:`tests.vehicle_dynamics`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from smoother.config.model import Vehicle
from smoother.errors import ConfigError, ScenarioError
from smoother.rotations import R_to_quat_wxyz, R_to_rpy, quat_wxyz_to_R, rpy_to_R
from smoother.vehicle import HydrodynamicModel, Mismatch, rigid_body_mass_matrix
from tests.rotation_helpers import so3_exp
from tests.vehicle_dynamics import (
    body_acceleration,
    coriolis_matrix,
    damping_matrix,
    eta_dot,
    restoring_force,
)
from tests.vehicle_fixtures import bluerov2_vehicle, falcon_vehicle

FloatArray = np.ndarray


# ---------------------------------------------------------------- helpers


def _numerical_jacobian(
    f: Callable[[FloatArray], FloatArray], x: FloatArray, h: float = 1e-6
) -> FloatArray:
    """Central differences, step ``h`` per component."""
    columns = []
    for i in range(x.size):
        dx = np.zeros_like(x)
        dx[i] = h
        columns.append((f(x + dx) - f(x - dx)) / (2 * h))
    return np.stack(columns, axis=-1)


def _random_state(rng: np.random.Generator) -> tuple[FloatArray, FloatArray, FloatArray]:
    """nu_r with every component at least 0.1 away from 0 (|x| x is not smooth there)."""
    magnitude = np.concatenate([rng.uniform(0.1, 1.2, 3), rng.uniform(0.1, 0.8, 3)])
    nu_r = rng.choice([-1.0, 1.0], 6) * magnitude
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    tau = np.concatenate([rng.normal(0.0, 100.0, 3), rng.normal(0.0, 20.0, 3)])
    return nu_r, q, tau


def _random_mismatch(rng: np.random.Generator) -> Mismatch:
    added = rng.normal(0.0, 4.0, (6, 6))
    added = 0.5 * (added + added.T)
    np.fill_diagonal(added, 0.0)
    return Mismatch(
        added_mass_offdiag=added,
        linear_damping_coupling=rng.normal(0.0, 1.5, (6, 6)),
        quadratic_damping_speed_gain=0.5,
        thrust_loss_per_speed=0.1,
        thruster_time_constant=0.12,
    )


def _offset_heavy_falcon() -> Vehicle:
    """Falcon with its CG off the origin and 2 % negative buoyancy (exercises every g term)."""
    falcon = falcon_vehicle()
    return dataclasses.replace(
        falcon, r_b_cg=np.array([0.03, -0.02, 0.04]), displaced_volume=0.98 * 0.073
    )


def _models() -> dict[str, HydrodynamicModel]:
    rng = np.random.default_rng(11)
    return {
        "falcon": HydrodynamicModel(falcon_vehicle()),
        "falcon-mismatch": HydrodynamicModel(falcon_vehicle(), _random_mismatch(rng)),
        "falcon-offset-heavy": HydrodynamicModel(_offset_heavy_falcon(), _random_mismatch(rng)),
        "bluerov2": HydrodynamicModel(bluerov2_vehicle()),
    }


MODELS = _models()


def _potential_energy(model: HydrodynamicModel, p_n: FloatArray, R_nb: FloatArray) -> float:
    """Hydrostatic potential, J: weight at the CG, buoyancy at the CB, NED z down."""
    v = model.vehicle
    z_cg = p_n[2] + (R_nb @ v.r_b_cg)[2]
    z_cb = p_n[2] + (R_nb @ v.r_b_cb)[2]
    return float(-v.weight * z_cg + v.buoyancy * z_cb)


def _simulate(
    model: HydrodynamicModel,
    nu_r0: FloatArray,
    R_nb0: FloatArray,
    tau: FloatArray,
    *,
    dt: float,
    steps: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """RK4 on (p_n, q_nb_wxyz, nu_r) with constant tau, no current; q renormalised per step.

    Returns histories p_n (steps+1, 3), q (steps+1, 4), nu_r (steps+1, 6).
    """

    def rates(x: FloatArray) -> FloatArray:
        q, nu = x[3:7], x[7:]
        p_dot, q_dot = eta_dot(q, nu)
        return np.concatenate([p_dot, q_dot, model.nu_dot(nu, q, tau)])

    x = np.concatenate([np.zeros(3), R_to_quat_wxyz(R_nb0), nu_r0])
    history = [x]
    for _ in range(steps):
        k1 = rates(x)
        k2 = rates(x + 0.5 * dt * k1)
        k3 = rates(x + 0.5 * dt * k2)
        k4 = rates(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        x[3:7] /= np.linalg.norm(x[3:7])
        history.append(x)
    h = np.array(history)
    return h[:, :3], h[:, 3:7], h[:, 7:]


def _surge_terms(model: HydrodynamicModel) -> tuple[float, float, float]:
    """``(d_l, d_q, m_x)`` of the decoupled surge ``m_x u_dot = X - d_l u - d_q |u| u``."""
    v = model.vehicle
    return float(v.linear_damping[0]), float(v.quadratic_damping[0]), float(model.M[0, 0])


def _steady_surge(model: HydrodynamicModel, thrust: float) -> float:
    """Surge speed (m/s) where the surge thrust (N) balances the drag ``d_l u + d_q u^2``."""
    d_l, d_q, _ = _surge_terms(model)
    return float((-d_l + np.sqrt(d_l**2 + 4 * d_q * thrust)) / (2 * d_q))


# ---------------------------------------------------------------- mass and Coriolis


@pytest.mark.parametrize("name", list(MODELS))
def test_mass_matrix_is_symmetric_positive_definite(name: str) -> None:
    model = MODELS[name]
    np.testing.assert_allclose(model.M, model.M.T, atol=1e-12)
    assert np.linalg.eigvalsh(model.M)[0] > 0.0
    np.testing.assert_allclose(model.M, model.M_RB + model.M_A)
    np.testing.assert_allclose(model.M_inv @ model.M, np.eye(6), atol=1e-12)


def test_rigid_body_mass_matrix_gives_the_kinetic_energy() -> None:
    """1/2 nu^T M_RB nu = 1/2 m |v + omega x r_g|^2 + 1/2 omega^T I_cg omega."""
    rng = np.random.default_rng(5)
    mass, r_g = 73.0, np.array([0.03, -0.02, 0.04])
    inertia_cg = np.diag([5.17, 9.06, 8.27]) + 0.1 * np.ones((3, 3))
    M_RB = rigid_body_mass_matrix(mass, inertia_cg, r_g)
    for _ in range(5):
        nu = rng.normal(size=6)
        v, w = nu[:3], nu[3:]
        v_cg = v + np.cross(w, r_g)
        expected = 0.5 * mass * v_cg @ v_cg + 0.5 * w @ inertia_cg @ w
        assert 0.5 * nu @ M_RB @ nu == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", list(MODELS))
def test_coriolis_is_skew_symmetric(name: str) -> None:
    model = MODELS[name]
    rng = np.random.default_rng(2)
    for _ in range(5):
        nu = rng.normal(size=6)
        C = coriolis_matrix(model, nu)
        np.testing.assert_allclose(C, -C.T, atol=1e-12)
        assert abs(nu @ C @ nu) < 1e-9


@pytest.mark.parametrize("name", list(MODELS))
def test_nu_dot_is_eq_8b_of_the_textbook_terms(name: str) -> None:
    model = MODELS[name]
    rng = np.random.default_rng(4)
    for _ in range(3):
        nu, q, tau = _random_state(rng)
        expected = model.M_inv @ (
            tau
            - coriolis_matrix(model, nu) @ nu
            - damping_matrix(model, nu) @ nu
            - restoring_force(model, q)
        )
        np.testing.assert_allclose(model.nu_dot(nu, q, tau), expected, rtol=1e-12, atol=1e-12)


def test_mismatch_speed_gain_scales_quadratic_damping() -> None:
    """Against the navigation model, the mismatch adds ``k_s |v_r| d_q |nu| nu + D_c nu``."""
    vehicle = falcon_vehicle()
    coupling = np.zeros((6, 6))
    coupling[1, 5] = coupling[5, 1] = 2.0
    model = HydrodynamicModel(
        vehicle, Mismatch(linear_damping_coupling=coupling, quadratic_damping_speed_gain=0.4)
    )
    nu = np.array([0.6, 0.8, 0.0, 0.1, -0.3, 0.6])  # |v_r| = 1 m/s
    level, tau = np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(6)
    extra_damping = model.M @ (
        MODELS["falcon"].nu_dot(nu, level, tau) - model.nu_dot(nu, level, tau)
    )
    expected = 0.4 * vehicle.quadratic_damping * np.abs(nu) * nu + coupling @ nu
    np.testing.assert_allclose(extra_damping, expected, rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------- restoring


def _restoring(model: HydrodynamicModel, q: FloatArray) -> FloatArray:
    """``g(q)`` as the model applies it: at rest and without thrust ``M nu_dot = -g``."""
    at_rest: FloatArray = -model.M @ model.nu_dot(np.zeros(6), q, np.zeros(6))
    return at_rest


def test_restoring_is_the_gradient_of_the_hydrostatic_potential() -> None:
    """g(q) = dU/d[delta p_b, delta theta_b] for p' = p + R delta p_b, R' = R exp(delta theta)."""
    model = MODELS["falcon-offset-heavy"]
    rng = np.random.default_rng(8)
    for _ in range(4):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_wxyz_to_R(q)
        p = rng.normal(size=3)

        def potential(delta: FloatArray, R: FloatArray = R, p: FloatArray = p) -> FloatArray:
            return np.array([_potential_energy(model, p + R @ delta[:3], R @ so3_exp(delta[3:]))])

        gradient = _numerical_jacobian(potential, np.zeros(6))[0]
        np.testing.assert_allclose(_restoring(model, q), gradient, atol=1e-6)


def test_neutral_level_falcon_has_no_restoring_force_and_rights_a_roll() -> None:
    model = MODELS["falcon"]
    np.testing.assert_allclose(_restoring(model, np.array([1.0, 0.0, 0.0, 0.0])), 0.0, atol=1e-12)
    roll = np.deg2rad(10.0)
    g = _restoring(model, R_to_quat_wxyz(rpy_to_R(roll, 0.0, 0.0)))
    # g is on the left-hand side: the righting moment -g[3] opposes the roll.
    h = -model.vehicle.r_b_cb[2]
    assert g[3] == pytest.approx(model.vehicle.buoyancy * h * np.sin(roll), rel=1e-12)
    np.testing.assert_allclose(g[:3], 0.0, atol=1e-12)


def test_heavy_bluerov2_sinks_from_rest() -> None:
    model = MODELS["bluerov2"]
    v = model.vehicle
    nu_dot = model.nu_dot(np.zeros(6), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(6))
    assert nu_dot[2] == pytest.approx((v.weight - v.buoyancy) / model.M[2, 2], rel=1e-12)
    assert nu_dot[2] > 0.0  # down in FRD
    np.testing.assert_allclose(nu_dot[[0, 1, 3, 4, 5]], 0.0, atol=1e-12)


# ---------------------------------------------------------------- Jacobians


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("name", list(MODELS))
def test_nu_dot_jacobians_match_central_differences(name: str, seed: int) -> None:
    model = MODELS[name]
    nu, q, tau = _random_state(np.random.default_rng(seed))
    jac = model.nu_dot_and_jacobians(nu, q, tau)
    numerical_nu = _numerical_jacobian(lambda x: model.nu_dot(x, q, tau), nu)
    # The 4 quaternion components are perturbed directly (no normalisation).
    numerical_q = _numerical_jacobian(lambda x: model.nu_dot(nu, x, tau), q)
    numerical_tau = _numerical_jacobian(lambda x: model.nu_dot(nu, q, x), tau)
    np.testing.assert_allclose(jac.D_nudot_nu, numerical_nu, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(jac.D_nudot_q, numerical_q, rtol=1e-6, atol=1e-7)
    # tau enters linearly: its Jacobian is M_inv at any state
    np.testing.assert_allclose(numerical_tau, model.M_inv, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(jac.nu_dot, model.nu_dot(nu, q, tau), rtol=1e-13, atol=1e-12)


# ---------------------------------------------------------------- current (Fossen property 8.1)


def test_relative_velocity_form_equals_the_ground_velocity_form() -> None:
    """M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g = tau.

    nu = nu_r + [R_bn c_n; 0] for a constant current, so nu_dot = nu_r_dot - [omega x R_bn c_n; 0].
    """
    rng = np.random.default_rng(31)
    vehicle = _offset_heavy_falcon()
    model = HydrodynamicModel(vehicle, _random_mismatch(rng))
    rigid = HydrodynamicModel(dataclasses.replace(vehicle, added_mass=np.zeros((6, 6))))
    c_n = np.array([0.4, -0.3, 0.05])
    for _ in range(4):
        nu_r, q, tau = _random_state(rng)
        R_nb = quat_wxyz_to_R(q)
        v_c = R_nb.T @ c_n
        nu = nu_r + np.concatenate([v_c, np.zeros(3)])
        nu_r_dot = model.nu_dot(nu_r, q, tau)
        nu_dot = nu_r_dot - np.concatenate([np.cross(nu_r[3:], v_c), np.zeros(3)])
        C_A = coriolis_matrix(model, nu_r) - coriolis_matrix(rigid, nu_r)
        lhs = (
            model.M_RB @ nu_dot
            + coriolis_matrix(rigid, nu) @ nu
            + model.M_A @ nu_r_dot
            + C_A @ nu_r
            + damping_matrix(model, nu_r) @ nu_r
            + restoring_force(model, q)
        )
        np.testing.assert_allclose(lhs, tau, rtol=1e-10, atol=1e-9)
        # The inertial acceleration of the origin is the same from either velocity.
        a_ground = nu_dot[:3] + np.cross(nu[3:], nu[:3])
        np.testing.assert_allclose(body_acceleration(nu_r, nu_r_dot), a_ground, atol=1e-12)


# ---------------------------------------------------------------- simulated behaviour


def test_surge_decay_without_thrust_matches_the_closed_form() -> None:
    """m_x u_dot = -d_l u - d_q u^2: u(t) = d_l u0 / ((d_l + d_q u0) exp(d_l t / m_x) - d_q u0)."""
    model = MODELS["falcon"]
    u0, dt, steps = 1.2, 0.01, 1000
    nu0 = np.array([u0, 0, 0, 0, 0, 0])
    _, _, nu = _simulate(model, nu0, np.eye(3), np.zeros(6), dt=dt, steps=steps)
    t = dt * np.arange(steps + 1)
    d_l, d_q, m_x = _surge_terms(model)
    expected = d_l * u0 / ((d_l + d_q * u0) * np.exp(d_l * t / m_x) - d_q * u0)
    np.testing.assert_allclose(nu[:, 0], expected, rtol=1e-7)
    assert np.all(np.diff(nu[:, 0]) < 0.0)
    np.testing.assert_allclose(nu[:, 1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["falcon", "falcon-offset-heavy"])
def test_moving_vehicle_without_thrust_loses_energy_monotonically(name: str) -> None:
    model = MODELS[name] if name == "falcon" else HydrodynamicModel(_offset_heavy_falcon())
    nu0 = np.array([1.0, -0.4, 0.3, 0.3, -0.2, 0.5])
    dt, steps = 0.01, 1500
    p, q, nu = _simulate(model, nu0, rpy_to_R(0.2, -0.1, 1.0), np.zeros(6), dt=dt, steps=steps)
    energy = np.array(
        [
            0.5 * n @ model.M @ n + _potential_energy(model, pk, quat_wxyz_to_R(qk))
            for pk, qk, n in zip(p, q, nu, strict=True)
        ]
    )
    # Net weight makes the heavy vehicle sink, so its energy keeps falling; either way
    # D is dissipative: the total mechanical energy never rises.
    assert np.all(np.diff(energy) <= 1e-9 * np.abs(energy[0]))
    if name == "falcon":
        assert np.linalg.norm(nu[-1]) < 0.02 * np.linalg.norm(nu0)


def test_full_forward_thrust_settles_at_about_1_5_metres_per_second() -> None:
    model = MODELS["falcon"]
    forces = model.thrusters.static_forces(np.array([90.0, 90.0, 90.0, 90.0, 0.0]))
    tau = model.thrusters.tau(forces)
    _, q, nu = _simulate(model, np.zeros(6), np.eye(3), tau, dt=0.02, steps=1500)
    speed = float(np.linalg.norm(nu[-1, :3]))
    assert speed == pytest.approx(1.5, rel=0.05)
    # Steady state: X = d_l u + d_q u^2 (359.1 N -> 1.498 m/s), pitch from the 5 cm
    # thruster depth against the CB righting moment: B h sin(theta) = M.
    u_steady = _steady_surge(model, tau[0])
    assert nu[-1, 0] == pytest.approx(u_steady, rel=1e-4)
    pitch = R_to_rpy(quat_wxyz_to_R(q[-1]))[1]
    h = -model.vehicle.r_b_cb[2]
    assert pitch == pytest.approx(np.arcsin(tau[4] / (model.vehicle.buoyancy * h)), abs=1e-4)
    assert np.linalg.norm(model.nu_dot(nu[-1], q[-1], tau)) < 1e-4


@pytest.mark.parametrize("command_percent", [30.0, 60.0, 90.0])
def test_heave_and_pitch_are_passively_stable_in_straight_running(command_percent: float) -> None:
    """Linearised about the straight-running equilibrium, heave/pitch modes decay.

    The Falcon cannot control pitch, so the CB righting moment and the damping must
    beat the Munk moment (m_z - m_x) u w. States: body attitude error (right
    perturbation, dq/dtheta = 1/2 Xi(q)) and nu_r; the longitudinal block is
    (theta_y, u, w, q_y).
    """
    model = MODELS["falcon"]
    forces = model.thrusters.static_forces(np.array([command_percent] * 4 + [0.0]))
    tau = model.thrusters.tau(forces)
    u = _steady_surge(model, tau[0])
    theta = np.arcsin(tau[4] / (model.vehicle.buoyancy * -model.vehicle.r_b_cb[2]))
    q = R_to_quat_wxyz(rpy_to_R(0.0, theta, 0.0))
    nu = np.array([u, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(model.nu_dot(nu, q, tau), 0.0, atol=1e-10)
    jac = model.nu_dot_and_jacobians(nu, q, tau)
    w, x, y, z = q
    D_q_theta = 0.5 * np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])  # 1/2 Xi(q)
    A = np.zeros((9, 9))
    A[:3, 6:] = np.eye(3)
    A[3:, :3] = jac.D_nudot_q @ D_q_theta
    A[3:, 3:] = jac.D_nudot_nu
    longitudinal = [1, 3, 5, 7]
    eigenvalues = np.linalg.eigvals(A[np.ix_(longitudinal, longitudinal)])
    assert np.all(eigenvalues.real < -0.1)


def test_neutral_falcon_holds_depth_and_returns_to_level_from_a_tilt() -> None:
    model = MODELS["falcon"]
    at_rest = model.nu_dot(np.zeros(6), np.array([1.0, 0.0, 0.0, 0.0]), np.zeros(6))
    np.testing.assert_allclose(at_rest, 0.0, atol=1e-12)

    dt, steps = 0.01, 2000
    roll0, pitch0 = np.deg2rad(20.0), np.deg2rad(-15.0)
    tilted = rpy_to_R(roll0, pitch0, 0.3)
    p, q, _ = _simulate(model, np.zeros(6), tilted, np.zeros(6), dt=dt, steps=steps)
    np.testing.assert_allclose(p, 0.0, atol=1e-9)  # neutral: the tilt moves nothing
    rpy = np.array([R_to_rpy(quat_wxyz_to_R(qk)) for qk in q])
    # Damped righting: the peak |roll| and |pitch| fall from one 2.5 s window to the next.
    peaks = np.array([np.abs(rpy[k : k + 250, :2]).max(axis=0) for k in range(0, steps, 250)])
    assert np.all(np.diff(peaks, axis=0) < 0.0)
    assert np.all(np.abs(rpy[-1, :2]) < np.deg2rad(0.1))


# ---------------------------------------------------------------- thrust, mismatch, validation


def test_thrust_tau_without_mismatch_is_the_allocation() -> None:
    model = MODELS["falcon"]
    forces = np.array([100.0, -50.0, 20.0, 80.0, 30.0])
    np.testing.assert_allclose(
        model.thrust_tau(forces, np.array([1.5, 0.3, 0, 0, 0, 0])), model.thrusters.tau(forces)
    )


def test_thrust_loss_reduces_thrust_along_the_inflow() -> None:
    k_t = 0.2
    model = HydrodynamicModel(falcon_vehicle(), Mismatch(thrust_loss_per_speed=k_t))
    forces = np.full(5, 100.0)
    ahead = model.thrust_tau(forces, np.array([1.0, 0, 0, 0, 0, 0]))
    scale = 1.0 - k_t / np.sqrt(2.0)  # d_i . v_r = cos 45 deg for the horizontal thrusters
    expected = model.thrusters.tau(forces * np.array([scale] * 4 + [1.0]))
    np.testing.assert_allclose(ahead, expected, atol=1e-12)
    astern = model.thrust_tau(forces, np.array([-1.0, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(astern, model.thrusters.tau(forces), atol=1e-12)
    fast = model.thrust_tau(forces, np.array([20.0, 0, 0, 0, 0, 0]))
    np.testing.assert_allclose(fast, model.thrusters.tau(np.array([0, 0, 0, 0, 100.0])))


def test_mismatch_time_constant_overrides_the_thrusters() -> None:
    model = HydrodynamicModel(falcon_vehicle(), Mismatch(thruster_time_constant=0.12))
    np.testing.assert_allclose(model.thrusters.time_constants, 0.12)
    np.testing.assert_allclose(MODELS["falcon"].thrusters.time_constants, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"added_mass_offdiag": np.ones((6, 6))}, "zero diagonal"),
        ({"added_mass_offdiag": np.triu(np.ones((6, 6)), 1)}, "symmetric"),
        ({"linear_damping_coupling": np.zeros((3, 3))}, "must be 6x6"),
        ({"quadratic_damping_speed_gain": -1.0}, ">= 0"),
        ({"thruster_time_constant": -0.1}, ">= 0 s"),
    ],
)
def test_mismatch_rejects_invalid_values(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        Mismatch(**kwargs)  # type: ignore[arg-type]


def test_model_rejects_energy_adding_coupling() -> None:
    coupling = np.zeros((6, 6))
    coupling[0, 0] = -40.0
    with pytest.raises(ScenarioError, match="positive semi-definite"):
        HydrodynamicModel(falcon_vehicle(), Mismatch(linear_damping_coupling=coupling))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"linear_damping": -np.ones(6)}, "positive magnitudes"),
        ({"added_mass": np.zeros(6)}, "added_mass must have shape"),
        ({"mass": 0.0}, "mass must be > 0"),
        ({"added_mass": -200.0 * np.eye(6)}, "not positive definite"),
    ],
)
def test_model_rejects_invalid_vehicles(change: dict[str, object], message: str) -> None:
    vehicle = dataclasses.replace(falcon_vehicle(), **change)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=message):
        HydrodynamicModel(vehicle)
