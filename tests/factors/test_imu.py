"""IMU preintegration: parameters, exact windows, noiseless prediction, Jacobians, NEES."""

from __future__ import annotations

import itertools

import gtsam
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from factors.imu import (
    combined_imu_factor,
    make_preintegration_params,
    preintegrate,
    rotate_by_rates,
)
from factors.keys import KeyframeKeys
from factors.testing import check_factor_jacobians
from tests.factors.helpers import (
    key_names,
    mean_nees_band,
    perturbed_pose,
    random_rotation,
    solve_and_nees,
)

GRAVITY = 9.81
G_N = np.array([0.0, 0.0, GRAVITY])
GYRO_DENSITY = 3.4e-4  # rad/s/sqrt(Hz)
ACCEL_DENSITY = 4e-3  # m/s^2/sqrt(Hz)
GYRO_WALK = 3.9e-5  # rad/s^2/sqrt(Hz)
ACCEL_WALK = 6e-3  # m/s^3/sqrt(Hz)
R_B_IMU = gtsam.Rot3.RzRyRx(0.02, -0.03, np.pi / 2).matrix()
T_B_IMU = np.array([0.12, -0.05, 0.2])
K0, K1 = KeyframeKeys.at(0), KeyframeKeys.at(1)


def _params() -> gtsam.PreintegrationCombinedParams:
    return make_preintegration_params(
        gyro_noise_density=GYRO_DENSITY,
        accel_noise_density=ACCEL_DENSITY,
        gyro_bias_random_walk=GYRO_WALK,
        accel_bias_random_walk=ACCEL_WALK,
        R_b_imu=R_B_IMU,
        t_b_imu=T_B_IMU,
        gravity=GRAVITY,
    )


def _imu_samples(omega_b: np.ndarray, f_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the IMU at (R_B_IMU, T_B_IMU) measures for constant body rate and specific force."""
    R_imu_b = R_B_IMU.T
    f_imu = R_imu_b @ (f_b + np.cross(omega_b, np.cross(omega_b, T_B_IMU)))
    return f_imu, R_imu_b @ omega_b


def _true_state(start: gtsam.NavState, omega_b: np.ndarray, f_b: np.ndarray, T: float):
    """Exact state after T s of constant body rate and body specific force (tight ODE solve)."""

    def rhs(_: float, y: np.ndarray) -> np.ndarray:
        R = y[:9].reshape(3, 3)
        return np.concatenate([(R @ gtsam.Rot3.Hat(omega_b)).ravel(), R @ f_b + G_N, y[9:12]])

    y0 = np.concatenate([start.attitude().matrix().ravel(), start.velocity(), start.position()])
    y = solve_ivp(rhs, (0.0, T), y0, rtol=1e-12, atol=1e-13).y[:, -1]
    return gtsam.Rot3(y[:9].reshape(3, 3)), y[9:12], y[12:15]


def _constant_samples(rate_hz: float, T: float, f_imu: np.ndarray, omega_imu: np.ndarray):
    count = round(rate_hz * T)
    t_ns = np.arange(count, dtype=np.int64) * round(1e9 / rate_hz)
    return t_ns, np.tile(f_imu, (count, 1)), np.tile(omega_imu, (count, 1))


START = gtsam.NavState(
    gtsam.Rot3.RzRyRx(0.1, -0.2, 0.7), np.array([3.0, 4.0, 5.0]), np.array([1.0, 0.2, -0.1])
)
ZERO_BIAS = gtsam.imuBias.ConstantBias()


def test_params_hold_continuous_densities_mounting_and_ned_gravity() -> None:
    params = _params()
    np.testing.assert_allclose(params.getGyroscopeCovariance(), GYRO_DENSITY**2 * np.eye(3))
    np.testing.assert_allclose(params.getAccelerometerCovariance(), ACCEL_DENSITY**2 * np.eye(3))
    np.testing.assert_allclose(params.getBiasOmegaCovariance(), GYRO_WALK**2 * np.eye(3))
    np.testing.assert_allclose(params.getBiasAccCovariance(), ACCEL_WALK**2 * np.eye(3))
    np.testing.assert_allclose(params.n_gravity, [0.0, 0.0, GRAVITY])
    body_P_sensor = params.getBodyPSensor()
    assert body_P_sensor is not None
    np.testing.assert_allclose(body_P_sensor.rotation().matrix(), R_B_IMU, atol=1e-12)
    np.testing.assert_allclose(body_P_sensor.translation(), T_B_IMU)


def test_constant_acceleration_without_rotation_is_predicted_exactly() -> None:
    omega_b, f_b = np.zeros(3), np.array([0.4, -0.3, -9.5])
    t_ns, f_imu, omega_imu = _constant_samples(100.0, 1.0, *_imu_samples(omega_b, f_b))
    pim = preintegrate(
        _params(), t_ns, f_imu, omega_imu, t_start_ns=0, t_end_ns=1_000_000_000, bias=ZERO_BIAS
    )
    predicted = pim.predict(START, ZERO_BIAS)
    R_true, v_true, p_true = _true_state(START, omega_b, f_b, 1.0)
    np.testing.assert_allclose(predicted.velocity(), v_true, atol=1e-9)
    np.testing.assert_allclose(predicted.position(), p_true, atol=1e-9)
    np.testing.assert_allclose(predicted.attitude().matrix(), R_true.matrix(), atol=1e-12)


def test_rotating_trajectory_is_predicted_to_first_order_in_the_sample_period() -> None:
    """GTSAM holds the attitude of each sample's start: error O(dt), rotation exact."""
    omega_b, f_b, T = np.array([0.1, -0.2, 0.3]), np.array([0.5, -0.3, -9.0]), 1.0
    R_true, v_true, p_true = _true_state(START, omega_b, f_b, T)
    errors = []
    for rate_hz in (200.0, 400.0):
        t_ns, f_imu, omega_imu = _constant_samples(rate_hz, T, *_imu_samples(omega_b, f_b))
        pim = preintegrate(
            _params(), t_ns, f_imu, omega_imu, t_start_ns=0, t_end_ns=10**9, bias=ZERO_BIAS
        )
        predicted = pim.predict(START, ZERO_BIAS)
        assert np.linalg.norm(R_true.localCoordinates(predicted.attitude())) < 1e-12
        v_error = np.linalg.norm(predicted.velocity() - v_true)
        p_error = np.linalg.norm(predicted.position() - p_true)
        leading = 0.5 * np.linalg.norm(omega_b) * np.linalg.norm(f_b) * T / rate_hz
        assert v_error <= leading
        assert p_error <= leading * T / 2.0 * 1.05
        errors.append((v_error, p_error))
    (v200, p200), (v400, p400) = errors
    assert v200 / v400 == pytest.approx(2.0, rel=0.02)
    assert p200 / p400 == pytest.approx(2.0, rel=0.02)


def _random_samples(count: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    t_ns = np.cumsum(rng.integers(4_000_000, 6_000_000, size=count)).astype(np.int64)
    f_imu = np.array([0.3, -0.2, -9.7]) + 0.5 * rng.normal(size=(count, 3))
    omega_imu = 0.3 * rng.normal(size=(count, 3))
    return t_ns, f_imu, omega_imu


BIAS = gtsam.imuBias.ConstantBias(np.array([0.02, -0.01, 0.03]), np.array([1e-3, 2e-3, -1e-3]))


def test_window_integrates_the_split_samples_with_ns_durations() -> None:
    t_ns, f_imu, omega_imu = _random_samples(20)
    start, end = int(t_ns[3]) + 1_234_567, int(t_ns[12]) + 7
    pim = preintegrate(_params(), t_ns, f_imu, omega_imu, t_start_ns=start, t_end_ns=end, bias=BIAS)
    manual = gtsam.PreintegratedCombinedMeasurements(_params(), BIAS)
    edges = [start, *t_ns[4:13].tolist(), end]
    for k, (t0, t1) in enumerate(itertools.pairwise(edges)):
        manual.integrateMeasurement(f_imu[3 + k], omega_imu[3 + k], (t1 - t0) * 1e-9)
    assert pim.deltaTij() == pytest.approx((end - start) * 1e-9, rel=1e-14)
    np.testing.assert_array_equal(pim.deltaRij().matrix(), manual.deltaRij().matrix())
    np.testing.assert_array_equal(pim.deltaVij(), manual.deltaVij())
    np.testing.assert_array_equal(pim.deltaPij(), manual.deltaPij())
    np.testing.assert_array_equal(pim.preintMeasCov(), manual.preintMeasCov())


def test_splitting_a_window_inside_a_sample_equals_one_window() -> None:
    """Chained windows predict what one window predicts, up to GTSAM's per-step scheme.

    GTSAM's tangent-space update is second order per step, so cutting one
    sample in two changes the prediction by O(|omega| |f| dt^2) (about 1e-5 here).
    """
    t_ns, f_imu, omega_imu = _random_samples(300)
    start, middle, end = int(t_ns[3]) + 1_234_567, int(t_ns[150]) + 2_222_222, int(t_ns[290]) + 7
    params = _params()
    whole, first, second = (
        preintegrate(params, t_ns, f_imu, omega_imu, t_start_ns=a, t_end_ns=b, bias=BIAS)
        for a, b in ((start, end), (start, middle), (middle, end))
    )
    assert first.deltaTij() + second.deltaTij() == pytest.approx(whole.deltaTij(), rel=1e-14)
    chained = second.predict(first.predict(START, BIAS), BIAS)
    direct = whole.predict(START, BIAS)
    assert np.linalg.norm(direct.attitude().localCoordinates(chained.attitude())) < 1e-5
    np.testing.assert_allclose(chained.velocity(), direct.velocity(), atol=1e-4)
    np.testing.assert_allclose(chained.position(), direct.position(), atol=1e-4)


def test_sample_shapes_are_checked() -> None:
    t_ns = np.arange(10, dtype=np.int64) * 10_000_000
    with pytest.raises(ValueError, match=r"f_imu must have shape \(10, 3\)"):
        preintegrate(
            _params(),
            t_ns,
            np.zeros((9, 3)),
            np.zeros((10, 3)),
            t_start_ns=0,
            t_end_ns=50_000_000,
            bias=ZERO_BIAS,
        )
    with pytest.raises(ValueError, match="gyro_noise_density"):
        make_preintegration_params(
            gyro_noise_density=0.0,
            accel_noise_density=1e-3,
            gyro_bias_random_walk=1e-5,
            accel_bias_random_walk=1e-4,
            R_b_imu=np.eye(3),
            t_b_imu=np.zeros(3),
        )


def _imu_values(rng: np.random.Generator) -> gtsam.Values:
    values = gtsam.Values()
    for keys in (K0, K1):
        values.insert(keys.pose, gtsam.Pose3(random_rotation(rng), rng.normal(size=3)))
        values.insert(keys.velocity, rng.normal(size=3))
        values.insert(
            keys.bias,
            gtsam.imuBias.ConstantBias(0.1 * rng.normal(size=3), 0.01 * rng.normal(size=3)),
        )
    return values


@pytest.mark.parametrize("near_zero_error", [False, True])
def test_combined_imu_factor_jacobians(near_zero_error: bool) -> None:
    rng = np.random.default_rng(2)
    t_ns, f_imu, omega_imu = _constant_samples(
        100.0, 0.5, *_imu_samples(np.array([0.2, 0.1, -0.3]), np.array([0.1, 0.2, -9.8]))
    )
    pim = preintegrate(
        _params(), t_ns, f_imu, omega_imu, t_start_ns=0, t_end_ns=500_000_000, bias=ZERO_BIAS
    )
    factor = combined_imu_factor(pim, K0, K1)
    assert key_names(factor) == ["x0", "v0", "x1", "v1", "b0", "b1"]
    values = _imu_values(rng)
    if near_zero_error:
        bias = values.atConstantBias(K0.bias)
        start = gtsam.NavState(values.atPose3(K0.pose), values.atPoint3(K0.velocity))
        end = pim.predict(start, bias)
        values.update(K1.pose, end.pose().retract(1e-6 * rng.normal(size=6)))
        values.update(K1.velocity, end.velocity())
        values.update(K1.bias, bias)
    check_factor_jacobians(factor, values, rtol=1e-4, atol=1e-4)


def _imu_nees(seed: int, density_scale: float) -> float:
    """One keyframe interval of 1 s at 400 Hz; priors at keyframe 0; NEES of keyframe 1.

    The biases random-walk sample by sample with the configured densities, as
    the CombinedImuFactor assumes (its covariance includes the walk's effect on
    the preintegrated velocity and position).
    """
    rng = np.random.default_rng(seed)
    rate_hz, T = 400.0, 1.0
    omega_b, f_b = np.array([0.04, -0.03, 0.05]), np.array([0.3, -0.2, -9.6])
    t_ns, f_true, omega_true = _constant_samples(rate_hz, T, *_imu_samples(omega_b, f_b))
    bias_sigmas = np.array([1e-3, 1e-3, 1e-3, 1e-5, 1e-5, 1e-5])
    walk_per_sample = np.concatenate([np.full(3, ACCEL_WALK), np.full(3, GYRO_WALK)]) / np.sqrt(
        rate_hz
    )
    steps = walk_per_sample * rng.normal(size=(t_ns.size, 6))
    biases = bias_sigmas * rng.normal(size=6) + np.vstack([np.zeros(6), np.cumsum(steps, axis=0)])
    f_imu, omega_imu = f_true + biases[:-1, :3], omega_true + biases[:-1, 3:]
    clean = preintegrate(
        _params(), t_ns, f_true, omega_true, t_start_ns=0, t_end_ns=10**9, bias=ZERO_BIAS
    )
    pose0 = gtsam.Pose3(random_rotation(rng, 0.3), rng.normal(size=3))
    velocity0 = np.array([1.0, -0.5, 0.2])
    state1 = clean.predict(gtsam.NavState(pose0, velocity0), ZERO_BIAS)
    bias0, bias1 = biases[0], biases[-1]
    truth = gtsam.Values()
    truth.insert(K0.pose, pose0)
    truth.insert(K0.velocity, velocity0)
    truth.insert(K0.bias, gtsam.imuBias.ConstantBias(bias0[:3], bias0[3:]))
    truth.insert(K1.pose, state1.pose())
    truth.insert(K1.velocity, state1.velocity())
    truth.insert(K1.bias, gtsam.imuBias.ConstantBias(bias1[:3], bias1[3:]))

    per_sample = np.sqrt(rate_hz)
    f_noisy = f_imu + ACCEL_DENSITY * per_sample * rng.normal(size=f_imu.shape)
    omega_noisy = omega_imu + GYRO_DENSITY * per_sample * rng.normal(size=omega_imu.shape)
    params = make_preintegration_params(
        gyro_noise_density=GYRO_DENSITY * density_scale,
        accel_noise_density=ACCEL_DENSITY * density_scale,
        gyro_bias_random_walk=GYRO_WALK,
        accel_bias_random_walk=ACCEL_WALK,
        R_b_imu=R_B_IMU,
        t_b_imu=T_B_IMU,
        gravity=GRAVITY,
    )
    pim = preintegrate(
        params, t_ns, f_noisy, omega_noisy, t_start_ns=0, t_end_ns=10**9, bias=ZERO_BIAS
    )
    pose_sigmas = np.array([1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3])
    graph = gtsam.NonlinearFactorGraph()
    graph.add(combined_imu_factor(pim, K0, K1))
    graph.add(
        gtsam.PriorFactorPose3(
            K0.pose,
            perturbed_pose(pose0, rng, pose_sigmas),
            gtsam.noiseModel.Diagonal.Sigmas(pose_sigmas),
        )
    )
    graph.add(
        gtsam.PriorFactorVector(
            K0.velocity,
            velocity0 + 1e-3 * rng.normal(size=3),
            gtsam.noiseModel.Isotropic.Sigma(3, 1e-3),
        )
    )
    prior_bias = bias0 + bias_sigmas * rng.normal(size=6)
    graph.add(
        gtsam.PriorFactorConstantBias(
            K0.bias,
            gtsam.imuBias.ConstantBias(prior_bias[:3], prior_bias[3:]),
            gtsam.noiseModel.Diagonal.Sigmas(bias_sigmas),
        )
    )
    initial = gtsam.Values()
    for keys in (K0, K1):
        initial.insert(keys.pose, pose0)
        initial.insert(keys.velocity, velocity0)
        initial.insert(keys.bias, gtsam.imuBias.ConstantBias())
    return solve_and_nees(graph, initial, truth, [K1.pose, K1.velocity, K1.bias])


SEEDS = range(50)


def test_imu_factor_nees_is_consistent_with_continuous_densities() -> None:
    low, high = mean_nees_band(len(SEEDS), 15)
    mean = float(np.mean([_imu_nees(seed, 1.0) for seed in SEEDS]))
    assert low < mean < high


def test_imu_nees_detects_densities_given_as_half_their_value() -> None:
    _, high = mean_nees_band(len(SEEDS), 15)
    assert np.mean([_imu_nees(seed, 0.5) for seed in SEEDS]) > high


def test_rotate_by_rates_is_the_exponential_map() -> None:
    rng = np.random.default_rng(3)
    vectors = rng.normal(size=(20, 3))
    angles = np.vstack([rng.normal(scale=0.3, size=(19, 3)), np.zeros((1, 3))])
    expected = [gtsam.Rot3.Expmap(a).matrix() @ x for a, x in zip(angles, vectors, strict=True)]
    np.testing.assert_allclose(rotate_by_rates(vectors, angles), expected, atol=1e-12)


@pytest.mark.parametrize("split_ns", [None, 3_000_000])
def test_a_centred_hold_rotates_each_sample_to_its_instant(split_ns: int | None) -> None:
    """At rest, pitching at 0.5 rad/s: the samples (100 Hz, each measured in the middle of
    its hold) carry gravity's reaction turning with the body. Rotated by the attitude at the
    start of its hold, each would tilt it by 2.5 mrad (0.025 m/s of false velocity in a
    second); rotated to its instant, none is left (also across a split at a keyframe)."""
    params = make_preintegration_params(
        gyro_noise_density=GYRO_DENSITY,
        accel_noise_density=ACCEL_DENSITY,
        gyro_bias_random_walk=GYRO_WALK,
        accel_bias_random_walk=ACCEL_WALK,
        R_b_imu=np.eye(3),
        t_b_imu=np.zeros(3),
        gravity=GRAVITY,
    )
    rate = 0.5
    period_ns = 10_000_000
    hold_ns = np.arange(101, dtype=np.int64) * period_ns
    sample_ns = hold_ns + period_ns // 2
    R0 = gtsam.Rot3.RzRyRx(0.1, -0.2, 0.7)
    omega = np.array([0.0, rate, 0.0])
    f_imu = np.array(
        [-(R0.compose(gtsam.Rot3.Expmap(omega * t * 1e-9))).matrix().T @ G_N for t in sample_ns]
    )
    omega_imu = np.tile(omega, (hold_ns.shape[0], 1))
    state = gtsam.NavState(R0, np.zeros(3), np.zeros(3))
    edges = [0, 1_000_000_000] if split_ns is None else [0, 500_000_000 + split_ns, 1_000_000_000]

    def velocity(samples: np.ndarray | None) -> np.ndarray:
        current = state
        for start, end in itertools.pairwise(edges):
            pim = preintegrate(
                params,
                hold_ns,
                f_imu,
                omega_imu,
                t_start_ns=start,
                t_end_ns=end,
                bias=ZERO_BIAS,
                sample_t_ns=samples,
            )
            current = pim.predict(current, ZERO_BIAS)
        return np.asarray(current.velocity())

    assert np.linalg.norm(velocity(None)) > 0.02
    assert np.linalg.norm(velocity(sample_ns)) < 2e-4
