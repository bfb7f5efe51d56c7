"""The full pass equals a full batch optimisation; its marginals equal the dense inverse."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
import scipy.linalg

from factors.keys import KeyframeKeys
from smoother.graph.batch import gauss_newton, keyframe_ordering
from smoother.graph.incremental import run_forward
from smoother.graph.marginals import keyframe_marginals
from smoother.graph.options import SmootherOptions
from smoother.graph.run import prepare
from smoother.simulate import Simulation, run_scenario

#: 16 s of DVL outage in the middle: the velocity is unobserved there (the hard case for
#: covariance recovery), bridged by the hydrodynamic model.
OPTIONS = SmootherOptions(dvl_outages_s=((12.0, 28.0),))


@pytest.fixture(scope="module")
def mission() -> Simulation:
    """40 s of the lake transect, realistic sensors."""
    return run_scenario("lake-transect", seed=11, duration_s=40.0)


@pytest.fixture(scope="module")
def solved(mission: Simulation):
    prepared = prepare(mission.sensor_data, mission.config, OPTIONS)
    forward = run_forward(prepared.builder, prepared.initial)
    ordering = keyframe_ordering(len(prepared.schedule), prepared.builder.global_keys())
    batch = gauss_newton(
        forward.graph,
        forward.values,
        ordering,
        max_iterations=OPTIONS.batch_max_iterations,
        relative_tolerance=OPTIONS.batch_relative_tolerance,
    )
    return prepared, forward, batch, ordering


def _positions(values: gtsam.Values, count: int) -> np.ndarray:
    return np.array([values.atPose3(KeyframeKeys.at(k).pose).translation() for k in range(count)])


def test_full_pass_equals_levenberg_marquardt(solved, mission: Simulation):
    prepared, forward, batch, ordering = solved
    count = len(prepared.schedule)
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-10)
    params.setAbsoluteErrorTol(1e-10)
    params.setMaxIterations(50)
    params.setOrdering(ordering)
    params.setLinearSolverType("MULTIFRONTAL_QR")
    reference = gtsam.LevenbergMarquardtOptimizer(forward.graph, forward.values, params).optimize()
    ours, theirs = _positions(batch.values, count), _positions(reference, count)
    truth = mission.truth.at(prepared.schedule.t_ns).p_n
    rms_error = np.sqrt(np.mean(np.sum((theirs - truth)[:, :2] ** 2, axis=1)))
    rms_difference = np.sqrt(np.mean(np.sum((ours - theirs) ** 2, axis=1)))
    assert batch.converged
    assert rms_difference <= 0.01 * rms_error
    assert forward.graph.error(batch.values) <= forward.graph.error(reference) * (1 + 1e-6)


def test_marginals_equal_the_dense_inverse(solved):
    prepared, _, batch, ordering = solved
    count = len(prepared.schedule)
    marginals = keyframe_marginals(
        batch.linear, batch.values, count, prepared.builder.global_keys()
    )
    A, _ = batch.linear.jacobian(ordering)
    R = scipy.linalg.qr(A, mode="r")[0][: A.shape[1]]
    R_inv = scipy.linalg.solve_triangular(R, np.eye(R.shape[0]))
    covariance = R_inv @ R_inv.T
    for k in range(count):
        i = 18 * k  # X (6), V (3), B (6), C (3) per keyframe in the ordering
        R_nb = batch.values.atPose3(KeyframeKeys.at(k).pose).rotation().matrix()
        expected = {
            "theta": covariance[i : i + 3, i : i + 3],
            "p": R_nb @ covariance[i + 3 : i + 6, i + 3 : i + 6] @ R_nb.T,
            "v": covariance[i + 6 : i + 9, i + 6 : i + 9],
            "c": covariance[i + 15 : i + 18, i + 15 : i + 18],
        }
        ours = {
            "theta": marginals.cov_theta_b[k],
            "p": marginals.cov_p_n[k],
            "v": marginals.cov_v_n[k],
            "c": marginals.cov_c_n[k],
        }
        for name, block in expected.items():
            np.testing.assert_allclose(
                ours[name],
                block,
                rtol=1e-6,
                atol=1e-9 * np.abs(block).max(),
                err_msg=f"{name} of keyframe {k}",
            )
    # the globals are the last block of the ordering
    size = sum(batch.values.zeroVectors().at(key).size for key in prepared.builder.global_keys())
    stacked = scipy.linalg.block_diag(*marginals.globals.values())
    np.testing.assert_allclose(np.diag(stacked), np.diag(covariance[-size:, -size:]), rtol=1e-6)
