"""The estimator-independent summary (``mission_summary``) and the run folders of a
comparison (``write_run``), on synthetic data: DVL availability, mean current, files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.config.packaged import packaged_vehicle_path
from smoother.estimate import Estimate, EstimatorOptions
from smoother.pipeline.runs import ComparedRun, RunOutcome, write_run
from smoother.pipeline.summary import dvl_availability, mean_current_m_s, mission_summary
from smoother.streams import DvlSamples, ImuSamples, SensorData

T0 = 1_700_000_000_000_000_000
S = 1_000_000_000


@pytest.fixture(scope="module")
def config() -> Config:
    return load_config(packaged_vehicle_path("falcon"))


def _data(dvl_valid_s: list[float] | None, *, invalid_s: tuple[float, ...] = ()) -> SensorData:
    t_ns = T0 + np.arange(0, 10 * S + 1, S // 10, dtype=np.int64)  # 10 s of IMU at 10 Hz
    imu = ImuSamples(t_ns=t_ns, f_imu=np.zeros((len(t_ns), 3)), omega_imu=np.zeros((len(t_ns), 3)))
    if dvl_valid_s is None:
        return SensorData(imu=imu)
    stamps = sorted([*dvl_valid_s, *invalid_s])
    n = len(stamps)
    dvl = DvlSamples(
        t_ns=T0 + (np.array(stamps) * S).astype(np.int64),
        v_dvl=np.zeros((n, 3)),
        cov_dvl=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        valid=np.array([s not in invalid_s for s in stamps], dtype=bool),
        altitude=np.full(n, 5.0),
        beam_ranges=np.full((n, 4), 5.0),
    )
    return SensorData(imu=imu, dvl=dvl)


def _estimate(c_n: np.ndarray | None, files: dict[str, str] | None = None) -> Estimate:
    n = 11
    cov = np.tile(np.eye(3) * 0.04, (n, 1, 1))
    return Estimate(
        estimator="test",
        t_ns=T0 + np.arange(n, dtype=np.int64) * S,
        p_n=np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)]),
        q_nb_wxyz=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
        v_n=np.zeros((n, 3)),
        v_b=np.zeros((n, 3)),
        cov_p_n=cov,
        cov_v_n=cov,
        cov_theta_b=cov,
        c_n=c_n,
        cov_c_n=None if c_n is None else cov,
        files=files or {},
    )


def test_dvl_availability_counts_seconds_with_a_valid_report(config: Config):
    data = _data([0.5, 1.2, 1.7, 5.5], invalid_s=(3.5, 7.5))
    assert dvl_availability(data, config) == pytest.approx(3 / 10)
    assert dvl_availability(data, config, [(1.0, 2.0)]) == pytest.approx(2 / 10)


def test_dvl_availability_is_zero_for_a_silent_dvl_and_none_without_one(config: Config):
    assert dvl_availability(_data([], invalid_s=(1.0, 2.0)), config) == 0.0
    assert dvl_availability(_data(None), config) == 0.0  # configured, but no report arrived
    sensors = dataclasses.replace(config.sensors, dvl=None)
    no_dvl = dataclasses.replace(config, sensors=sensors, topics={})
    assert dvl_availability(_data(None), no_dvl) is None


def test_mean_current_is_the_norm_of_the_mean_horizontal_vector():
    n = 11
    c_n = np.zeros((n, 3))
    c_n[:, 0], c_n[:, 1], c_n[:, 2] = 0.3, 0.4, 0.5  # vertical does not count
    c_n[5:, :2] = 0.0
    assert mean_current_m_s(_estimate(c_n)) == pytest.approx(0.5 * 5 / 11)
    c_n[5:, :2] = [-0.3, -0.4]  # a current that reverses half-way nets almost nothing
    assert mean_current_m_s(_estimate(c_n)) == pytest.approx(0.5 / 11)
    assert mean_current_m_s(_estimate(None)) is None


def test_mission_summary_has_every_fact(config: Config):
    summary = mission_summary(
        _estimate(np.tile([0.1, 0.0, 0.0], (11, 1))), _data([1.0]), config, EstimatorOptions()
    )
    assert summary["duration_s"] == pytest.approx(10.0)
    assert summary["distance_m"] == pytest.approx(10.0)
    assert summary["dvl_availability"] == pytest.approx(0.1)
    assert summary["mean_current_m_s"] == pytest.approx(0.1)
    assert summary["final_position_sigma_m"] == pytest.approx(np.sqrt(0.08))
    assert summary["final_position_sigma_n_m"] == pytest.approx([0.2, 0.2, 0.2])


def test_a_comparison_run_folder_gets_the_estimators_files(config: Config, tmp_path: Path):
    estimate = _estimate(None, files={"current.csv": "t_ns\n", "calibration.json": "{}\n"})
    outcome = RunOutcome(
        run=ComparedRun("isam2", "isam2"),
        options=EstimatorOptions(),
        estimate=estimate,
        error=None,
        traceback=None,
        run_time_s=1.0,
    )
    write_run(tmp_path / "isam2", outcome, _data([1.0]), config)
    names = sorted(p.name for p in (tmp_path / "isam2").iterdir())
    assert names == [
        "calibration.json",
        "current.csv",
        "summary.json",
        "trajectory.csv",
        "trajectory.tum",
    ]
    summary = json.loads((tmp_path / "isam2" / "summary.json").read_text())
    assert summary["run"] == "isam2" and summary["mean_current_m_s"] is None
