"""Magnetometer factors: tilt-compensated yaw (wrap-safe) and the built-in direction factor."""

from __future__ import annotations

import math

import gtsam
import numpy as np
import pytest

from factors.heading import (
    HeadingErrorKnots,
    direction_sigma,
    field_declination,
    field_direction_factor,
    heading_factor,
    heading_sigma,
    wrap_angle,
)
from factors.noise import RobustSpec
from factors.testing import check_factor_jacobians
from tests.factors.helpers import mean_nees_band, perturbed_pose, solve_and_nees

POSE_KEY = gtsam.symbol_shorthand.X(0)
#: Lake Vaettern field (paper section V.A), NED, tesla.
FIELD_N = np.array([15661e-9, 1103e-9, 47978e-9])
FIELD_SIGMA = 50e-9  # T per axis (0.5 mG)
R_B_MAG = gtsam.Rot3.RzRyRx(np.pi, 0.0, np.pi / 2).matrix()


def _pose(roll: float, pitch: float, yaw: float) -> gtsam.Pose3:
    return gtsam.Pose3(gtsam.Rot3.Ypr(yaw, pitch, roll), np.array([1.0, -2.0, 5.0]))


def _measured_field(pose: gtsam.Pose3, field_n: np.ndarray = FIELD_N) -> np.ndarray:
    """Field in the magnetometer frame: R_mag_b R_bn m_n."""
    return R_B_MAG.T @ pose.rotation().unrotate(field_n)


def _values(pose: gtsam.Pose3) -> gtsam.Values:
    values = gtsam.Values()
    values.insert(POSE_KEY, pose)
    return values


def _textbook_yaw(roll: float, pitch: float, m_b: np.ndarray, declination: float) -> float:
    """Tilt-compensated compass: X_h, Y_h from roll/pitch, yaw = atan2(-Y_h, X_h) + D."""
    mx, my, mz = m_b
    x_h = (
        mx * math.cos(pitch)
        + my * math.sin(roll) * math.sin(pitch)
        + mz * math.cos(roll) * math.sin(pitch)
    )
    y_h = my * math.cos(roll) - mz * math.sin(roll)
    return math.atan2(-y_h, x_h) + declination


def test_declination_and_sigma_of_the_lake_field() -> None:
    assert field_declination(FIELD_N) == pytest.approx(math.atan2(1103.0, 15661.0))
    assert heading_sigma(FIELD_SIGMA, FIELD_N) == pytest.approx(
        FIELD_SIGMA / math.hypot(15661e-9, 1103e-9)
    )
    assert direction_sigma(FIELD_SIGMA, FIELD_N) == pytest.approx(
        FIELD_SIGMA / math.sqrt(15661e-9**2 + 1103e-9**2 + 47978e-9**2)
    )
    with pytest.raises(ValueError, match="no horizontal part"):
        field_declination(np.array([0.0, 0.0, 4e-5]))
    with pytest.raises(ValueError, match="field_n is zero"):
        direction_sigma(FIELD_SIGMA, np.zeros(3))


@pytest.mark.parametrize(("roll", "pitch", "yaw"), [(0.3, -0.2, 1.0), (-0.4, 0.5, -2.9)])
def test_residual_equals_textbook_tilt_compensation(roll: float, pitch: float, yaw: float) -> None:
    true_pose = _pose(roll, pitch, yaw)
    measured = _measured_field(true_pose)
    declination = field_declination(FIELD_N)
    factor = heading_factor(
        POSE_KEY, measured, R_b_mag=R_B_MAG, declination=declination, sigma=0.01
    )
    assert factor.unwhitenedError(_values(true_pose))[0] == pytest.approx(0.0, abs=1e-12)
    estimate = _pose(roll + 0.05, pitch - 0.04, yaw + 0.3)
    m_b = R_B_MAG @ measured
    expected = wrap_angle(_textbook_yaw(roll + 0.05, pitch - 0.04, m_b, declination) - (yaw + 0.3))
    assert factor.unwhitenedError(_values(estimate))[0] == pytest.approx(expected, abs=1e-12)


def test_wrap_at_pi_gives_a_small_residual_and_exact_jacobians() -> None:
    declination = field_declination(FIELD_N)
    measured = _measured_field(_pose(0.1, -0.2, -math.pi + 0.01))
    factor = heading_factor(
        POSE_KEY, measured, R_b_mag=R_B_MAG, declination=declination, sigma=0.01
    )
    values = _values(_pose(0.1, -0.2, math.pi - 0.01))
    assert factor.unwhitenedError(values)[0] == pytest.approx(0.02, abs=1e-9)
    check_factor_jacobians(factor, values)


@pytest.mark.parametrize("robust", [None, RobustSpec.huber(), RobustSpec.tukey(20.0)])
@pytest.mark.parametrize("offset", [1e-5, 0.4])
def test_heading_jacobians(robust: RobustSpec | None, offset: float) -> None:
    rng = np.random.default_rng(5)
    roll, pitch = rng.uniform(-0.6, 0.6, size=2)
    truth = _pose(roll, pitch, rng.uniform(-math.pi, math.pi))
    factor = heading_factor(
        POSE_KEY,
        _measured_field(truth),
        R_b_mag=R_B_MAG,
        declination=field_declination(FIELD_N),
        sigma=0.05,
        robust=robust,
    )
    check_factor_jacobians(factor, _values(truth.retract(offset * rng.normal(size=6))))


@pytest.mark.parametrize("weight", [0.0, 0.3, 1.0])
def test_heading_error_knots_jacobians_and_residual(weight: float) -> None:
    """With the heading error ``psi`` between two knots the residual drops by ``psi``; the
    Jacobians of the pose and both knots match central differences."""
    rng = np.random.default_rng(6)
    truth = _pose(0.1, -0.2, 1.0)
    knots = HeadingErrorKnots(gtsam.symbol_shorthand.E(0), gtsam.symbol_shorthand.E(1), weight)
    kwargs = {"R_b_mag": R_B_MAG, "declination": field_declination(FIELD_N), "sigma": 0.05}
    plain = heading_factor(POSE_KEY, _measured_field(truth), **kwargs)  # type: ignore[arg-type]
    factor = heading_factor(
        POSE_KEY,
        _measured_field(truth),
        heading_error=knots,
        **kwargs,  # type: ignore[arg-type]
    )
    values = _values(truth.retract(0.1 * rng.normal(size=6)))
    values.insert(knots.earlier, np.array([0.02]))
    values.insert(knots.later, np.array([-0.03]))
    psi = (1.0 - weight) * 0.02 + weight * -0.03
    assert factor.unwhitenedError(values)[0] == pytest.approx(
        plain.unwhitenedError(values)[0] - psi, abs=1e-12
    )
    check_factor_jacobians(factor, values)


@pytest.mark.parametrize("offset", [1e-5, 0.4])
def test_direction_factor_jacobians(offset: float) -> None:
    rng = np.random.default_rng(6)
    truth = _pose(0.2, -0.1, 2.0)
    factor = field_direction_factor(
        POSE_KEY,
        _measured_field(truth),
        R_b_mag=R_B_MAG,
        field_n=FIELD_N,
        sigma=direction_sigma(FIELD_SIGMA, FIELD_N),
    )
    check_factor_jacobians(factor, _values(truth.retract(offset * rng.normal(size=6))))


def test_heading_matches_the_direction_factor_on_a_level_pose() -> None:
    """Horizontal field, level pose: both carry the same yaw information and error."""
    field_n = np.array([18e-6, -6e-6, 0.0])
    yaw_error = 1e-3
    measured = _measured_field(_pose(0.0, 0.0, 0.8 + yaw_error), field_n)
    values = _values(_pose(0.0, 0.0, 0.8))
    heading = heading_factor(
        POSE_KEY,
        measured,
        R_b_mag=R_B_MAG,
        declination=field_declination(field_n),
        sigma=heading_sigma(FIELD_SIGMA, field_n),
    )
    direction = field_direction_factor(
        POSE_KEY,
        measured,
        R_b_mag=R_B_MAG,
        field_n=field_n,
        sigma=direction_sigma(FIELD_SIGMA, field_n),
    )
    A_heading, _ = heading.linearize(values).jacobian()
    A_direction, _ = direction.linearize(values).jacobian()
    yaw_information = [float(A[:, 2] @ A[:, 2]) for A in (A_heading, A_direction)]
    assert yaw_information[0] == pytest.approx(yaw_information[1], rel=1e-4)
    assert heading.unwhitenedError(values)[0] == pytest.approx(yaw_error, rel=1e-9)
    assert np.linalg.norm(direction.unwhitenedError(values)) == pytest.approx(yaw_error, rel=1e-4)


def test_invalid_inputs_raise() -> None:
    with pytest.raises(ValueError, match="field_mag is zero"):
        heading_factor(POSE_KEY, np.zeros(3), R_b_mag=np.eye(3), declination=0.0, sigma=0.1)
    with pytest.raises(ValueError, match="heading sigma"):
        heading_factor(POSE_KEY, np.ones(3), R_b_mag=np.eye(3), declination=0.0, sigma=-1.0)


PRIOR_SIGMAS = np.array([5e-4, 5e-4, 0.3, 1.0, 1.0, 1.0])
SAMPLES = 5
SEEDS = range(40)


def _magnetometer_nees(seed: int, build, field_sigma_scale: float = 1.0) -> float:
    """A tilted pose, a prior, five noisy field samples (isotropic 3-D field noise)."""
    rng = np.random.default_rng(seed)
    truth_pose = _pose(
        0.2 * rng.choice([-1.0, 1.0]), -0.15 * rng.choice([-1.0, 1.0]), rng.uniform(-np.pi, np.pi)
    )
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.PriorFactorPose3(
            POSE_KEY,
            perturbed_pose(truth_pose, rng, PRIOR_SIGMAS),
            gtsam.noiseModel.Diagonal.Sigmas(PRIOR_SIGMAS),
        )
    )
    for _ in range(SAMPLES):
        measured = _measured_field(truth_pose) + FIELD_SIGMA * rng.normal(size=3)
        graph.add(build(measured, FIELD_SIGMA * field_sigma_scale))
    initial = _values(truth_pose.retract(np.array([0.0, 0.0, 0.2, 0.0, 0.0, 0.0])))
    return solve_and_nees(graph, initial, _values(truth_pose), [POSE_KEY])


def _heading(measured: np.ndarray, field_sigma: float) -> gtsam.CustomFactor:
    return heading_factor(
        POSE_KEY,
        measured,
        R_b_mag=R_B_MAG,
        declination=field_declination(FIELD_N),
        sigma=heading_sigma(field_sigma, FIELD_N),
    )


def _direction(measured: np.ndarray, field_sigma: float) -> gtsam.AttitudeFactorPose3:
    return field_direction_factor(
        POSE_KEY,
        measured,
        R_b_mag=R_B_MAG,
        field_n=FIELD_N,
        sigma=direction_sigma(field_sigma, FIELD_N),
    )


@pytest.mark.parametrize("build", [_heading, _direction], ids=["heading", "direction"])
def test_nees_is_consistent(build) -> None:
    low, high = mean_nees_band(len(SEEDS), 6)
    assert low < np.mean([_magnetometer_nees(seed, build) for seed in SEEDS]) < high


@pytest.mark.parametrize("build", [_heading, _direction], ids=["heading", "direction"])
def test_nees_detects_an_understated_sigma(build) -> None:
    _, high = mean_nees_band(len(SEEDS), 6)
    assert np.mean([_magnetometer_nees(seed, build, 0.5) for seed in SEEDS]) > high


def _heading_without_tilt_jacobian(measured: np.ndarray, field_sigma: float) -> gtsam.CustomFactor:
    """The yaw residual with a Jacobian that ignores the levelling (yaw only): wrong."""
    correct = _heading(measured, field_sigma)

    def error(_: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None):
        if H is not None:
            R_nb = values.atPose3(POSE_KEY).rotation().matrix()
            H[0] = np.hstack([-(R_nb.T @ np.array([0.0, 0.0, 1.0])), np.zeros(3)]).reshape(1, 6)
        return correct.unwhitenedError(values)

    return gtsam.CustomFactor(correct.noiseModel(), [POSE_KEY], error)


def test_nees_detects_a_jacobian_without_the_tilt_terms() -> None:
    _, high = mean_nees_band(len(SEEDS), 6)
    nees = [_magnetometer_nees(seed, _heading_without_tilt_jacobian) for seed in SEEDS]
    assert np.mean(nees) > high
