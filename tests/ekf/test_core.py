"""Algorithm 1: time and measurement updates, Joseph form, stacking, gating, normalisation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from smoother.ekf.core import CovarianceForm, MeasurementBlock, measurement_update, time_update
from smoother.ekf.kinematic import KinematicModel, KinematicNoise
from smoother.ekf.layout import StateLayout
from smoother.ekf.measurements import DvlModel, GyroscopeModel, MagnetometerModel
from smoother.ekf.tuning import EkfTuning, initial_covariance
from smoother.errors import EstimationError
from tests.ekf.conftest import state_for
from tests.ekf.fixtures import dvl_spec, falcon_config, imu_spec, mag_spec

MODEL = KinematicModel(KinematicNoise(0.3, 0.2), extended=False)
LAYOUT: StateLayout = MODEL.layout


def _prior(seed: int) -> tuple[np.ndarray, np.ndarray]:
    x = state_for(LAYOUT, seed)
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((LAYOUT.n, LAYOUT.n)) * 0.05
    P = A @ A.T + 1e-3 * np.eye(LAYOUT.n)
    pred = time_update(MODEL, x, P, None, 0.01, max_step_s=0.05)  # tangent quaternion block
    return pred.x, pred.P


def _blocks(
    x: np.ndarray, seed: int, gate: float | None = None, *, linear: bool = False
) -> list[MeasurementBlock]:
    rng = np.random.default_rng(100 + seed)
    out = []
    second = DvlModel(LAYOUT, dvl_spec()) if linear else MagnetometerModel(LAYOUT, mag_spec())
    for model, R in (
        (GyroscopeModel(LAYOUT, imu_spec()), 1e-4 * np.eye(3)),
        (second, 1e-3 * np.eye(3)),
    ):
        h, H = model.predict(x)
        y = h + rng.standard_normal(3) * 0.02
        out.append(MeasurementBlock(y, h, H, R, gate))
    return out


@pytest.mark.parametrize("seed", range(3))
def test_joseph_equals_eq_37c_for_the_optimal_gain(seed: int) -> None:
    x, P = _prior(seed)
    blocks = _blocks(x, seed)
    joseph = measurement_update(x, P, blocks, LAYOUT, form=CovarianceForm.JOSEPH)
    standard = measurement_update(x, P, blocks, LAYOUT, form=CovarianceForm.STANDARD)
    np.testing.assert_allclose(joseph.x, standard.x, atol=1e-14)
    np.testing.assert_allclose(joseph.P, standard.P, atol=1e-12)
    assert np.linalg.eigvalsh(joseph.P)[0] > -1e-12


@pytest.mark.parametrize("seed", range(3))
def test_stacked_update_equals_sequential_updates(seed: int) -> None:
    """Block-diagonal R and linear models: one stacked update = one update per sensor."""
    x, P = _prior(seed)
    blocks = _blocks(x, seed, linear=True)
    stacked = measurement_update(x, P, blocks, LAYOUT, form=CovarianceForm.JOSEPH)
    first = measurement_update(x, P, blocks[:1], LAYOUT, form=CovarianceForm.JOSEPH)
    second = blocks[1]
    h2 = second.h + second.H @ (first.x - x)
    seq = measurement_update(
        first.x,
        first.P,
        [MeasurementBlock(second.y, h2, second.H, second.R, None)],
        LAYOUT,
        form=CovarianceForm.JOSEPH,
    )
    np.testing.assert_allclose(stacked.P, seq.P, atol=1e-12)
    # equal up to the quaternion normalisation after each update (second order in dq)
    np.testing.assert_allclose(stacked.x, seq.x, atol=1e-5)


def test_nis_and_gating() -> None:
    x, P = _prior(4)
    gate = float(chi2.ppf(0.9999, 3))
    blocks = _blocks(x, 4, gate)
    bad = blocks[1]
    blocks[1] = MeasurementBlock(bad.y + 0.5, bad.h, bad.H, bad.R, gate)  # an outlier
    result = measurement_update(x, P, blocks, LAYOUT, form=CovarianceForm.JOSEPH)
    for k, b in enumerate(blocks):
        S = b.H @ P @ b.H.T + b.R
        r = b.y - b.h
        assert result.nis[k] == pytest.approx(float(r @ np.linalg.solve(S, r)), rel=1e-10)
        np.testing.assert_allclose(result.sigma[3 * k : 3 * k + 3], np.sqrt(np.diag(S)))
    assert result.accepted == [True, False]
    only_first = measurement_update(x, P, blocks[:1], LAYOUT, form=CovarianceForm.JOSEPH)
    np.testing.assert_allclose(result.x, only_first.x, atol=1e-14)
    np.testing.assert_allclose(result.P, only_first.P, atol=1e-14)


def test_all_gated_leaves_the_prior() -> None:
    x, P = _prior(5)
    blocks = [MeasurementBlock(b.y + 10.0, b.h, b.H, b.R, 1.0) for b in _blocks(x, 5)]
    result = measurement_update(x, P, blocks, LAYOUT, form=CovarianceForm.JOSEPH)
    assert result.accepted == [False, False]
    assert result.x is x and result.P is P


def test_quaternion_normalised_and_covariance_tangent() -> None:
    x, P = _prior(6)
    q = LAYOUT.q
    assert np.linalg.norm(x[q]) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(P[q, q] @ x[q], np.zeros(4), atol=1e-15)
    result = measurement_update(x, P, _blocks(x, 6), LAYOUT, form=CovarianceForm.JOSEPH)
    assert np.linalg.norm(result.x[q]) == pytest.approx(1.0, abs=1e-15)
    # the update moved q tangentially (the gain has no radial component): the radial
    # change is the normalisation's second-order -|dq|^2 / 2 only
    dq = result.x[q] - x[q]
    assert float(np.linalg.norm(dq)) > 1e-3
    assert abs(float(dq @ x[q])) < float(dq @ dq)


def test_initial_covariance_is_tangent_and_sized() -> None:
    x = state_for(LAYOUT, 1)
    tuning = EkfTuning()
    P0 = initial_covariance(
        LAYOUT, x[LAYOUT.q], falcon_config(), tuning, velocity_sigma=0.1, depth_sigma=0.01
    )
    np.testing.assert_allclose(P0[LAYOUT.q, LAYOUT.q] @ x[LAYOUT.q], np.zeros(4), atol=1e-16)
    assert P0[0, 0] == pytest.approx(tuning.initial_position_sigma**2)
    assert P0[2, 2] == pytest.approx(0.01**2)


def test_non_positive_interval_is_an_error() -> None:
    x, P = _prior(0)
    with pytest.raises(EstimationError, match="non-positive"):
        time_update(MODEL, x, P, None, 0.0, max_step_s=0.05)
