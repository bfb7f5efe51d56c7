"""Hydrodynamic speed factor: zero residual on the model, Jacobians of every key against
central differences, the coupling terms, input checks, and NEES."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.axis_integration import ThrustSegments, predict_axis_speed
from factors.axis_parameters import Axis, AxisParameters
from factors.hydrodynamic_speed import CoriolisCoupling, hydrodynamic_speed_factor
from factors.keys import KeyframeKeys, model_scales_key
from factors.testing import check_factor_jacobians
from tests.factors.helpers import AXIS_PARAMS as PARAMS
from tests.factors.helpers import THRUST_SEGMENTS as SEGMENTS
from tests.factors.helpers import key_names, mean_nees_band, perturbed_pose, solve_and_nees

K0, K1 = KeyframeKeys.at(0), KeyframeKeys.at(1)
SCALES_KEY = model_scales_key(0)


def _values(
    R_i: gtsam.Rot3, nu_i: np.ndarray, R_j: gtsam.Rot3, nu_j: np.ndarray, c_n: np.ndarray
) -> gtsam.Values:
    """Keyframes with through-water body velocities ``nu`` in current ``c_n``."""
    values = gtsam.Values()
    values.insert(K0.pose, gtsam.Pose3(R_i, np.array([1.0, 2.0, 3.0])))
    values.insert(K1.pose, gtsam.Pose3(R_j, np.array([1.5, 2.1, 3.0])))
    values.insert(K0.velocity, R_i.rotate(nu_i) + c_n)
    values.insert(K1.velocity, R_j.rotate(nu_j) + c_n)
    values.insert(K0.current, c_n)
    values.insert(K0.bias, gtsam.imuBias.ConstantBias())
    values.insert(SCALES_KEY, np.array([1.1, 0.9]))
    return values


def _random_values(rng: np.random.Generator) -> gtsam.Values:
    return _values(
        gtsam.Rot3.Expmap(rng.normal(size=3)),
        rng.normal(size=3),
        gtsam.Rot3.Expmap(rng.normal(size=3)),
        rng.normal(size=3),
        0.3 * rng.normal(size=3),
    )


def test_residual_is_zero_when_the_state_follows_the_model() -> None:
    rng = np.random.default_rng(2)
    R_i, R_j, c_n = (
        gtsam.Rot3.Ypr(0.3, 0.05, -0.02),
        gtsam.Rot3.Ypr(0.6, 0.0, 0.03),
        np.array([0.2, -0.1, 0.0]),
    )
    nu_i = np.array([0.4, 0.1, -0.05])
    u_j = predict_axis_speed(PARAMS, nu_i[0], SEGMENTS, 1.1, 0.9).speed
    values = _values(R_i, nu_i, R_j, np.array([u_j, rng.normal(), rng.normal()]), c_n)
    factor = hydrodynamic_speed_factor(K0, K1, SEGMENTS, PARAMS, sigma=0.01, scales_key=SCALES_KEY)
    assert factor.unwhitenedError(values)[0] == pytest.approx(0.0, abs=1e-12)
    assert key_names(factor) == [
        "x0",
        "v0",
        "x1",
        "v1",
        "c0",
        "m0",
    ]
    fixed = hydrodynamic_speed_factor(
        K0, K1, SEGMENTS, PARAMS, sigma=0.01, drag_scale=1.1, thrust_scale=0.9
    )
    assert fixed.unwhitenedError(values)[0] == pytest.approx(0.0, abs=1e-12)
    assert len(fixed.keys()) == 5


def _coriolis(rng: np.random.Generator) -> CoriolisCoupling:
    return CoriolisCoupling(
        masses_b=np.array([113.0, 140.0, 170.0]),
        omega_b=0.5 * rng.normal(size=(SEGMENTS.force_n.size, 3)),
    )


@pytest.mark.parametrize("axis", list(Axis))
@pytest.mark.parametrize("coupled", [False, True])
@pytest.mark.parametrize("with_scales_key", [False, True])
def test_jacobians_at_a_random_point(axis: Axis, coupled: bool, with_scales_key: bool) -> None:
    rng = np.random.default_rng(3 + int(axis))
    factor = hydrodynamic_speed_factor(
        K0,
        K1,
        SEGMENTS,
        PARAMS,
        sigma=0.05,
        axis=axis,
        scales_key=SCALES_KEY if with_scales_key else None,
        coriolis=_coriolis(rng) if coupled else None,
    )
    check_factor_jacobians(factor, _random_values(rng))


@pytest.mark.parametrize("axis", list(Axis))
def test_jacobians_near_zero_error(axis: Axis) -> None:
    rng = np.random.default_rng(7)
    coriolis = _coriolis(rng)
    values = _random_values(rng)
    factor = hydrodynamic_speed_factor(
        K0, K1, SEGMENTS, PARAMS, sigma=0.05, axis=axis, scales_key=SCALES_KEY, coriolis=coriolis
    )
    residual = factor.unwhitenedError(values)[0]
    R_j = values.atPose3(K1.pose).rotation()
    shifted = gtsam.Values(values)
    shifted.update(
        K1.velocity, values.atPoint3(K1.velocity) - R_j.rotate(np.eye(3)[axis]) * (residual - 1e-5)
    )
    assert abs(factor.unwhitenedError(shifted)[0]) == pytest.approx(1e-5, rel=1e-6)
    check_factor_jacobians(factor, shifted)


@pytest.mark.parametrize(
    ("axis", "expected"),
    [
        # surge: m_y v_r r - m_z w_r q; sway: m_z w_r p - m_x u_r r; heave: m_x u_r q - m_y v_r p
        (Axis.SURGE, lambda m, nu, w: m[1] * nu[1] * w[2] - m[2] * nu[2] * w[1]),
        (Axis.SWAY, lambda m, nu, w: m[2] * nu[2] * w[0] - m[0] * nu[0] * w[2]),
        (Axis.HEAVE, lambda m, nu, w: m[0] * nu[0] * w[1] - m[1] * nu[1] * w[0]),
    ],
)
def test_coriolis_force_is_the_documented_term(axis: Axis, expected) -> None:
    """No thrust, no drag: over dt the speed changes by exactly dt F_coupling / m."""
    masses, omega_b = np.array([113.0, 140.0, 170.0]), np.array([0.3, -0.4, 0.7])
    nu = np.array([0.6, -0.3, 0.2])
    dt = 1e-3
    params = AxisParameters(mass=masses[axis], linear_drag=0.0, quadratic_drag=0.0)
    segments = ThrustSegments(np.array([dt]), np.array([0.0]))
    factor = hydrodynamic_speed_factor(
        K0,
        K1,
        segments,
        params,
        sigma=0.01,
        axis=axis,
        coriolis=CoriolisCoupling(masses_b=masses, omega_b=omega_b.reshape(1, 3)),
    )
    rotation = gtsam.Rot3.Ypr(0.4, -0.1, 0.2)
    values = _values(rotation, nu, rotation, nu, np.array([0.1, 0.2, 0.0]))
    change = -factor.unwhitenedError(values)[0]
    assert change == pytest.approx(dt * expected(masses, nu, omega_b) / masses[axis], rel=1e-9)


def test_invalid_coupling_raises() -> None:
    with pytest.raises(ValueError, match="rate rows"):
        hydrodynamic_speed_factor(
            K0,
            K1,
            SEGMENTS,
            PARAMS,
            sigma=0.01,
            coriolis=CoriolisCoupling(masses_b=np.ones(3), omega_b=np.zeros((2, 3))),
        )
    with pytest.raises(ValueError, match="masses_b"):
        CoriolisCoupling(masses_b=np.array([1.0, 0.0, 1.0]), omega_b=np.zeros((1, 3)))


KEYFRAMES = 9
INTERVAL_SEGMENTS = 10  # 20 Hz thrust over 0.5 s intervals
PROCESS_SIGMA = 0.01  # m/s per interval
TRUE_SCALES = np.array([1.1, 0.9])
POSE_SIGMAS = np.array([0.005, 0.005, 0.005, 1.0, 1.0, 1.0])
VELOCITY_SIGMA = 0.02
CURRENT_SIGMAS = np.array([0.3, 0.3, 0.01])
SCALE_SIGMA = 0.2
SEEDS = range(40)


def _surge_nees(seed: int, claimed_sigma: float) -> float:
    """A turning run of 9 keyframes in a current; priors stand in for the other sensors."""
    rng = np.random.default_rng(seed)
    current_key = gtsam.symbol_shorthand.C(0)
    keys = [
        KeyframeKeys(
            pose=gtsam.symbol_shorthand.X(k),
            velocity=gtsam.symbol_shorthand.V(k),
            bias=0,
            current=current_key,
        )
        for k in range(KEYFRAMES)
    ]
    c_n = np.array([0.25, -0.15, 0.0])
    truth, graph, initial = gtsam.Values(), gtsam.NonlinearFactorGraph(), gtsam.Values()
    truth.insert(current_key, c_n)
    truth.insert(SCALES_KEY, TRUE_SCALES)
    u = 0.5
    for k, key in enumerate(keys):
        rotation = gtsam.Rot3.Ypr(0.3 * k, *(0.02 * rng.normal(size=2)))
        nu = np.array([u, 0.1 * rng.normal(), 0.05 * rng.normal()])
        pose = gtsam.Pose3(rotation, rng.normal(size=3))
        truth.insert(key.pose, pose)
        truth.insert(key.velocity, rotation.rotate(nu) + c_n)
        graph.add(
            gtsam.PriorFactorPose3(
                key.pose,
                perturbed_pose(pose, rng, POSE_SIGMAS),
                gtsam.noiseModel.Diagonal.Sigmas(POSE_SIGMAS),
            )
        )
        graph.add(
            gtsam.PriorFactorVector(
                key.velocity,
                truth.atPoint3(key.velocity) + VELOCITY_SIGMA * rng.normal(size=3),
                gtsam.noiseModel.Isotropic.Sigma(3, VELOCITY_SIGMA),
            )
        )
        initial.insert(key.pose, pose)
        initial.insert(key.velocity, truth.atPoint3(key.velocity))
        if k + 1 < KEYFRAMES:
            segments = ThrustSegments(
                np.full(INTERVAL_SEGMENTS, 0.05),
                rng.uniform(-150.0, 300.0) + 20.0 * rng.normal(size=INTERVAL_SEGMENTS),
            )
            graph.add(
                hydrodynamic_speed_factor(
                    key, keys[k + 1], segments, PARAMS, sigma=claimed_sigma, scales_key=SCALES_KEY
                )
            )
            u = (
                predict_axis_speed(PARAMS, u, segments, *TRUE_SCALES).speed
                + PROCESS_SIGMA * rng.normal()
            )
    graph.add(
        gtsam.PriorFactorPoint3(
            current_key,
            c_n + CURRENT_SIGMAS * rng.normal(size=3),
            gtsam.noiseModel.Diagonal.Sigmas(CURRENT_SIGMAS),
        )
    )
    graph.add(
        gtsam.PriorFactorVector(
            SCALES_KEY,
            TRUE_SCALES + SCALE_SIGMA * rng.normal(size=2),
            gtsam.noiseModel.Isotropic.Sigma(2, SCALE_SIGMA),
        )
    )
    initial.insert(current_key, np.zeros(3))
    initial.insert(SCALES_KEY, np.ones(2))
    return solve_and_nees(
        graph, initial, truth, [current_key, SCALES_KEY, *(key.velocity for key in keys)]
    )


NEES_DIM = 3 + 2 + 3 * KEYFRAMES


def test_nees_is_consistent() -> None:
    low, high = mean_nees_band(len(SEEDS), NEES_DIM)
    assert low < np.mean([_surge_nees(seed, PROCESS_SIGMA) for seed in SEEDS]) < high


def test_nees_detects_an_understated_sigma() -> None:
    _, high = mean_nees_band(len(SEEDS), NEES_DIM)
    assert np.mean([_surge_nees(seed, 0.5 * PROCESS_SIGMA) for seed in SEEDS]) > high
