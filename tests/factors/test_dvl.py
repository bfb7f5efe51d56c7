"""DVL velocity factor: measurement model, Jacobians, robust kernels, NEES."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.dvl import dvl_factor
from factors.keys import DVL_BORESIGHT_KEY, DVL_SCALE_KEY, KeyframeKeys
from factors.noise import RobustSpec
from factors.testing import check_factor_jacobians
from tests.factors.helpers import key_names, mean_nees_band, perturbed_pose, solve_and_nees

KEYS = KeyframeKeys.at(0)
R_B_DVL = gtsam.Rot3.Rz(np.pi / 4).matrix()
T_B_DVL = np.array([0.3, -0.1, 0.4])
R_B_IMU = gtsam.Rot3.RzRyRx(0.02, -0.03, np.pi / 2).matrix()
SIGMA = 0.01
BORESIGHT = gtsam.Rot3.RzRyRx(0.01, -0.02, 0.03)


def _truth(
    rng: np.random.Generator, scale: float = 0.01, *, boresight: bool = False
) -> gtsam.Values:
    values = gtsam.Values()
    attitude = gtsam.Rot3.RzRyRx(0.05, -0.1, rng.uniform(-np.pi, np.pi))
    values.insert(KEYS.pose, gtsam.Pose3(attitude, rng.normal(size=3)))
    values.insert(KEYS.velocity, np.array([1.2, -0.4, 0.1]) + 0.1 * rng.normal(size=3))
    values.insert(
        KEYS.bias,
        gtsam.imuBias.ConstantBias(0.05 * rng.normal(size=3), 0.01 * rng.normal(size=3)),
    )
    values.insert(DVL_SCALE_KEY, np.array([scale]))
    if boresight:
        values.insert(DVL_BORESIGHT_KEY, BORESIGHT)
    return values


def _dvl_measurement(values: gtsam.Values, omega_imu: np.ndarray) -> np.ndarray:
    """Velocity of the DVL point over ground, in the DVL frame, scaled by (1 + s)."""
    pose = values.atPose3(KEYS.pose)
    R_nb = pose.rotation().matrix()
    omega_b = R_B_IMU @ (omega_imu - values.atConstantBias(KEYS.bias).gyroscope())
    v_dvl_n = values.atPoint3(KEYS.velocity) + R_nb @ np.cross(omega_b, T_B_DVL)
    R_dvl_n = R_B_DVL.T @ R_nb.T
    gain = 1.0 + float(values.atVector(DVL_SCALE_KEY)[0])
    return np.asarray(gain * (R_dvl_n @ v_dvl_n), dtype=np.float64)


def _factor(
    measured: np.ndarray,
    omega_imu: np.ndarray,
    *,
    sigma: float = SIGMA,
    robust: RobustSpec | None = None,
    scale_key: int | None = DVL_SCALE_KEY,
    boresight_key: int | None = None,
) -> gtsam.CustomFactor:
    return dvl_factor(
        KEYS,
        measured,
        omega_imu,
        R_b_dvl=R_B_DVL,
        t_b_dvl=T_B_DVL,
        R_b_imu=R_B_IMU,
        sigma=sigma,
        robust=robust,
        scale_key=scale_key,
        boresight_key=boresight_key,
    )


def test_error_is_zero_for_the_model_measurement() -> None:
    rng = np.random.default_rng(0)
    truth = _truth(rng)
    omega = rng.normal(size=3)
    factor = _factor(_dvl_measurement(truth, omega), omega)
    np.testing.assert_allclose(factor.unwhitenedError(truth), np.zeros(3), atol=1e-14)
    assert key_names(factor) == ["x0", "v0", "b0", "s0"]


def test_scale_factor_multiplies_the_velocity() -> None:
    rng = np.random.default_rng(1)
    truth = _truth(rng, scale=0.0)
    omega = rng.normal(size=3)
    unscaled = _dvl_measurement(truth, omega)
    truth.update(DVL_SCALE_KEY, np.array([0.03]))
    error = _factor(unscaled, omega).unwhitenedError(truth)
    np.testing.assert_allclose(error, 0.03 * unscaled, atol=1e-14)


def test_boresight_rotates_the_measurement() -> None:
    """A DVL whose real frame is the configured one rotated by B measures B^T v."""
    rng = np.random.default_rng(3)
    truth = _truth(rng, boresight=True)
    omega = rng.normal(size=3)
    measured = BORESIGHT.matrix().T @ _dvl_measurement(truth, omega)
    factor = _factor(measured, omega, boresight_key=DVL_BORESIGHT_KEY)
    np.testing.assert_allclose(factor.unwhitenedError(truth), np.zeros(3), atol=1e-14)
    assert key_names(factor) == ["x0", "v0", "b0", "s0", "r0"]
    without = _factor(measured, omega, scale_key=None, boresight_key=DVL_BORESIGHT_KEY)
    assert key_names(without) == ["x0", "v0", "b0", "r0"]


@pytest.mark.parametrize("boresight_key", [None, DVL_BORESIGHT_KEY])
@pytest.mark.parametrize("scale_key", [None, DVL_SCALE_KEY])
@pytest.mark.parametrize(
    "robust", [None, RobustSpec.huber(), RobustSpec.cauchy(), RobustSpec.tukey(50.0)]
)
@pytest.mark.parametrize("near_zero_error", [False, True])
def test_jacobians(
    boresight_key: int | None,
    scale_key: int | None,
    robust: RobustSpec | None,
    near_zero_error: bool,
) -> None:
    rng = np.random.default_rng(2)
    values = _truth(rng, scale=0.05, boresight=True)
    omega = rng.normal(size=3)
    measured = _dvl_measurement(values, omega)
    measured += 1e-4 * rng.normal(size=3) if near_zero_error else 0.3 * rng.normal(size=3)
    factor = _factor(
        measured,
        omega,
        sigma=0.05,
        robust=robust,
        scale_key=scale_key,
        boresight_key=boresight_key,
    )
    check_factor_jacobians(factor, values)


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="velocity_dvl must have 3 elements"):
        _factor(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="R_b_dvl is not a rotation"):
        dvl_factor(
            KEYS,
            np.zeros(3),
            np.zeros(3),
            R_b_dvl=2 * np.eye(3),
            t_b_dvl=np.zeros(3),
            R_b_imu=np.eye(3),
            sigma=0.1,
        )
    with pytest.raises(ValueError, match="DVL sigma"):
        _factor(np.zeros(3), np.zeros(3), sigma=0.0)


PRIOR_POSE_SIGMAS = np.array([0.02, 0.02, 0.02, 0.5, 0.5, 0.5])
PRIOR_BIAS_SIGMAS = np.array([0.05, 0.05, 0.05, 0.02, 0.02, 0.02])
PINGS = 8


def _priors(truth: gtsam.Values, rng: np.random.Generator) -> gtsam.NonlinearFactorGraph:
    """Priors centred on noisy samples of the truth, with the sampling covariances."""
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.PriorFactorPose3(
            KEYS.pose,
            perturbed_pose(truth.atPose3(KEYS.pose), rng, PRIOR_POSE_SIGMAS),
            gtsam.noiseModel.Diagonal.Sigmas(PRIOR_POSE_SIGMAS),
        )
    )
    graph.add(
        gtsam.PriorFactorVector(
            KEYS.velocity,
            truth.atPoint3(KEYS.velocity) + 0.2 * rng.normal(size=3),
            gtsam.noiseModel.Isotropic.Sigma(3, 0.2),
        )
    )
    bias = truth.atConstantBias(KEYS.bias).vector() + PRIOR_BIAS_SIGMAS * rng.normal(size=6)
    graph.add(
        gtsam.PriorFactorConstantBias(
            KEYS.bias,
            gtsam.imuBias.ConstantBias(bias[:3], bias[3:]),
            gtsam.noiseModel.Diagonal.Sigmas(PRIOR_BIAS_SIGMAS),
        )
    )
    graph.add(
        gtsam.PriorFactorVector(
            DVL_SCALE_KEY,
            truth.atVector(DVL_SCALE_KEY) + 0.02 * rng.normal(size=1),
            gtsam.noiseModel.Isotropic.Sigma(1, 0.02),
        )
    )
    return graph


def _initial(truth: gtsam.Values) -> gtsam.Values:
    initial = gtsam.Values()
    initial.insert(KEYS.pose, truth.atPose3(KEYS.pose).retract(np.full(6, 0.01)))
    initial.insert(KEYS.velocity, np.zeros(3))
    initial.insert(KEYS.bias, gtsam.imuBias.ConstantBias())
    initial.insert(DVL_SCALE_KEY, np.zeros(1))
    return initial


def _dvl_nees(seed: int, claimed_sigma: float) -> float:
    """One keyframe seen by 8 pings at different gyro rates (excites the lever arm)."""
    rng = np.random.default_rng(seed)
    truth = _truth(rng)
    graph = _priors(truth, rng)
    for _ in range(PINGS):
        omega = 0.5 * rng.normal(size=3)
        measured = _dvl_measurement(truth, omega) + SIGMA * rng.normal(size=3)
        graph.add(_factor(measured, omega, sigma=claimed_sigma))
    keys = [KEYS.pose, KEYS.velocity, KEYS.bias, DVL_SCALE_KEY]
    return solve_and_nees(graph, _initial(truth), truth, keys)


SEEDS = range(40)


def test_nees_is_consistent() -> None:
    low, high = mean_nees_band(len(SEEDS), 16)
    assert low < np.mean([_dvl_nees(seed, SIGMA) for seed in SEEDS]) < high


def test_nees_detects_an_understated_sigma() -> None:
    _, high = mean_nees_band(len(SEEDS), 16)
    assert np.mean([_dvl_nees(seed, 0.5 * SIGMA) for seed in SEEDS]) > high


@pytest.mark.parametrize("robust", [RobustSpec.huber(), RobustSpec.cauchy(), RobustSpec.tukey()])
def test_robust_kernels_reject_outlier_pings(robust: RobustSpec) -> None:
    """Two of ten pings are 1 m/s off (bogus bottom lock).

    The robust estimate stays with the estimate from the eight good pings alone;
    the Gaussian one is pulled away. Started near the truth: a redescending
    kernel (Tukey) needs a start inside its basin, and the test is about the
    weighting, not global convergence.
    """
    rng = np.random.default_rng(7)
    truth = _truth(rng)
    good, bad = [], []
    for ping in range(10):
        omega = 0.5 * rng.normal(size=3)
        measured = _dvl_measurement(truth, omega) + SIGMA * rng.normal(size=3)
        if ping in (3, 8):
            bad.append((measured + np.array([1.0, -0.5, 0.3]), omega))
        else:
            good.append((measured, omega))
    start = gtsam.Values(truth)
    start.update(KEYS.velocity, truth.atPoint3(KEYS.velocity) + 0.01)

    def velocity(pings: list[tuple[np.ndarray, np.ndarray]], kernel: RobustSpec | None):
        graph = _priors(truth, np.random.default_rng(8))
        for measured, omega in pings:
            graph.add(_factor(measured, omega, robust=kernel))
        return gtsam.LevenbergMarquardtOptimizer(graph, start).optimize().atPoint3(KEYS.velocity)

    clean = velocity(good, None)
    assert np.linalg.norm(velocity(good + bad, None) - clean) > 0.1
    assert np.linalg.norm(velocity(good + bad, robust) - clean) < 0.01
