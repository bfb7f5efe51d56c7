"""RTS smoother: checkpoint re-runs are exact, and it equals the textbook recursion."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.ekf import kernels
from smoother.ekf.estimators import build_runner, initial_state
from smoother.ekf.rts import smooth
from smoother.ekf.runner import Outputs, write_output_row
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.errors import EstimationError
from tests.ekf.fixtures import falcon_config
from tests.ekf.synthetic import static_mission

CONFIG = falcon_config()


def _run(kind: FilterKind, interval: int, duration_s: float = 3.0):
    data = static_mission(CONFIG, duration_s=duration_s, seed=5)
    settings = EkfSettings(kind=kind, smooth=True, checkpoint_interval=interval, extended=True)
    runner = build_runner(data, CONFIG, settings)
    forward = runner.forward(initial_state(runner, data, CONFIG, settings))
    return runner, forward


@pytest.mark.parametrize("kind", list(FilterKind))
def test_checkpoint_interval_does_not_change_the_result(kind: FilterKind) -> None:
    runner_a, forward_a = _run(kind, 7)
    runner_b, forward_b = _run(kind, 10**6)
    assert len(forward_a.checkpoints) > 10 and len(forward_b.checkpoints) == 1
    a, b = smooth(runner_a, forward_a), smooth(runner_b, forward_b)
    for name in ("p_n", "q_nb_wxyz", "v_n", "cov_p_n", "cov_v_n", "cov_theta_b"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_equals_textbook_rts_with_a_pseudo_inverse() -> None:
    runner, forward = _run(FilterKind.KINEMATIC, 50)
    smoothed = smooth(runner, forward)
    expected = _stored_epoch_rts(runner, forward)
    np.testing.assert_allclose(smoothed.p_n, expected.p_n, atol=1e-9)
    np.testing.assert_allclose(smoothed.v_n, expected.v_n, atol=1e-9)
    np.testing.assert_allclose(smoothed.cov_p_n, expected.cov_p_n, atol=1e-10)
    np.testing.assert_allclose(smoothed.cov_theta_b, expected.cov_theta_b, atol=1e-10)


def test_smoothing_reduces_uncertainty_and_ends_at_the_filter() -> None:
    runner, forward = _run(FilterKind.HYDRODYNAMIC, 40)
    smoothed = smooth(runner, forward)
    filtered = forward.outputs
    np.testing.assert_allclose(smoothed.cov_p_n[-1], filtered.cov_p_n[-1], atol=1e-15)
    tr_s = np.trace(smoothed.cov_v_n, axis1=1, axis2=2)
    tr_f = np.trace(filtered.cov_v_n, axis1=1, axis2=2)
    assert np.all(tr_s <= tr_f * (1 + 1e-9))
    assert np.mean(tr_s[:-10] / tr_f[:-10]) < 0.9


def test_smoothing_needs_checkpoints() -> None:
    runner, forward = _run(FilterKind.KINEMATIC, 50, duration_s=1.0)
    with pytest.raises(EstimationError, match="checkpoint"):
        smooth(runner, dataclasses.replace(forward, checkpoints=[]))


def _stored_epoch_rts(runner, forward) -> Outputs:
    """Every epoch's filter quantities stored in one pass, then the plain backward recursion
    ``C = P_k|k F^T P_k+1|k^+`` (numpy's pseudo-inverse), normalised as the filter."""
    trace = runner.rerun(forward.checkpoints[0][1], 0, forward.epochs)
    lay = runner.layout
    x_s, P_s = trace.x_post[-1].copy(), trace.P_post[-1].copy()
    out = Outputs.create(forward.outputs.t_ns)
    row = len(out.t_ns) - 1
    for i in range(forward.epochs - 1, -1, -1):
        if i < forward.epochs - 1:
            gain = (
                trace.P_post[i]
                @ trace.F[i + 1].T
                @ np.linalg.pinv(trace.P_pred[i + 1], rcond=1e-13, hermitian=True)
            )
            x_s = trace.x_post[i] + gain @ (x_s - trace.x_pred[i + 1])
            P_s = trace.P_post[i] + gain @ (P_s - trace.P_pred[i + 1]) @ gain.T
            kernels.normalise(x_s, P_s, lay.q.start)
        if runner.plan.is_output[i]:
            write_output_row(out, row, lay, x_s, P_s)
            row -= 1
    return out


@pytest.mark.parametrize("kind", list(FilterKind))
def test_checkpointed_rts_equals_a_stored_epoch_rts_on_a_moving_vehicle(kind: FilterKind) -> None:
    """Paper mode on 8 s of the lake transect (realistic sensors, DVL fused): the
    checkpoint/re-run smoother equals the stored-epoch recursion, and the predicted
    covariance is tangent to the unit sphere with ``F^T q_pred = 0`` (what its gain needs)."""
    from smoother.simulate import run_scenario

    sim = run_scenario("lake-transect", seed=2, duration_s=8.0)
    settings = EkfSettings(kind=kind, smooth=True, use_dvl=True, checkpoint_interval=97)
    runner = build_runner(sim.sensor_data, sim.config, settings)
    forward = runner.forward(initial_state(runner, sim.sensor_data, sim.config, settings))
    smoothed = smooth(runner, forward)
    expected = _stored_epoch_rts(runner, forward)
    # the hydrodynamic P_k+1|k has condition numbers up to ~7e8 (the acceleration states'
    # Q_c / T): the LU solve with the rank-one fix and the pseudo-inverse agree to ~3e-9
    # (states) and ~3e-7 relative (covariances) there
    loose = 1.0 if kind is FilterKind.KINEMATIC else 10.0
    for name in ("p_n", "q_nb_wxyz", "v_n", "v_b"):
        np.testing.assert_allclose(
            getattr(smoothed, name), getattr(expected, name), atol=1e-9 * loose
        )
    for name in ("cov_p_n", "cov_v_n", "cov_theta_b"):
        scale = np.max(np.abs(getattr(expected, name)))
        np.testing.assert_allclose(
            getattr(smoothed, name),
            getattr(expected, name),
            rtol=1e-7 * loose,
            atol=1e-8 * scale,
            err_msg=name,
        )
    trace = runner.rerun(forward.checkpoints[0][1], 0, forward.epochs)
    q = runner.layout.q
    for i in range(1, forward.epochs, 50):
        e = trace.x_pred[i, q]
        assert abs(float(e @ e) - 1.0) < 1e-12
        assert np.max(np.abs(trace.P_pred[i][:, q] @ e)) < 1e-14 * np.max(trace.P_pred[i])
        assert np.max(np.abs(trace.F[i][q].T @ e)) < 1e-12
