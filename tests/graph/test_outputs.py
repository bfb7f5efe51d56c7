"""Files in OUT/ and the registered estimator."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smoother.estimate import EstimatorOptions, read_trajectory_csv
from smoother.graph.estimator import isam2, smoother_options
from smoother.graph.outputs import smoother_files, write_outputs
from smoother.graph.run import SmootherResult, run_isam2
from smoother.output import atomic_output_dir
from smoother.simulate import Simulation
from smoother.tum import read_tum


@pytest.fixture(scope="module")
def result(lake_short: Simulation) -> SmootherResult:
    return run_isam2(lake_short.sensor_data, lake_short.config)


def test_every_file_is_written_with_units(result: SmootherResult, tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as staging:
        write_outputs(staging, result)
    names = {p.name for p in out.iterdir()}
    assert names == {
        "trajectory.tum",
        "trajectory.csv",
        "causal.tum",
        "causal.csv",
        "current.csv",
        "dvl_residuals.csv",
        "mag_residuals.csv",
        "calibration.json",
        "summary.json",
    }
    smoothed = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_allclose(smoothed.p_n, result.smoothed.p_n, rtol=1e-8, atol=1e-8)
    assert smoothed.c_n is not None
    tum = read_tum(out / "causal.tum")
    np.testing.assert_array_equal(tum.t_ns, result.causal.t_ns)
    assert (
        (out / "current.csv")
        .read_text()
        .splitlines()[0]
        .startswith("t_ns,c_n_north [m/s],c_n_east [m/s],c_n_down [m/s],sigma_c_n_north [m/s]")
    )
    header = (out / "dvl_residuals.csv").read_text().splitlines()[0]
    assert header.endswith("nis [1],outlier [0/1]") and "residual_x [m/s]" in header
    calibration = json.loads((out / "calibration.json").read_text())
    assert {"surge_model", "sway_model", "dvl_scale_factor", "imu_bias_final"} <= set(calibration)
    summary = json.loads((out / "summary.json").read_text())
    for key in ("duration_s", "distance_travelled_m", "dvl_availability", "keyframes"):
        assert key in summary
    assert set(summary["stage_seconds"]) == {"plan", "forward", "batch", "marginals"}


def test_residual_files_flag_the_outliers(result: SmootherResult):
    files = smoother_files(result)
    rows = np.loadtxt(files["dvl_residuals.csv"].splitlines()[1:], delimiter=",")
    whitened = rows[:, 4:7]
    outlier = rows[:, -1].astype(bool)
    np.testing.assert_array_equal(outlier, np.linalg.norm(whitened, axis=1) > 4.0)


def test_registered_estimator_honours_the_shared_options(lake_short: Simulation):
    options = EstimatorOptions(use_dvl=False, use_mag=True, output_rate_hz=1.0)
    assert not smoother_options(options, lake_short.config).use_dvl
    estimate = isam2(lake_short.sensor_data, lake_short.config, options)
    assert estimate.estimator == "isam2"
    assert not estimate.summary["sensors"]["dvl"]
    slots = (estimate.t_ns[:-1] - estimate.t_ns[0]) // 1_000_000_000
    assert len(np.unique(slots)) == len(slots)  # at most one output per second (plus the last)
    assert len(estimate) >= 55
