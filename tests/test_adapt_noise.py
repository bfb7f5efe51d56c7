"""Noise that does not fit the recording: measured from the data, named by the verdict, and
adapted by ``reconstruct --adapt-noise`` (variance components over a few runs)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from smoother.cli import main
from smoother.config.loader import config_to_toml_dict, load_config
from smoother.estimate import read_trajectory_csv
from smoother.evaluation.noise import NoiseScales, measured_imu_noise, scaled_inputs
from smoother.simulate.recording import write_mission
from smoother.streams import ImuSamples
from smoother.tum import read_tum
from tests.ekf.fixtures import falcon_config

FACTOR = 10.0


def test_white_noise_is_measured_from_second_differences() -> None:
    config = falcon_config()
    spec = config.sensors.imu
    rng = np.random.default_rng(0)
    n, rate = 20_000, spec.rate_hz
    t = np.arange(n, dtype=np.int64) * int(1e9 / rate)
    motion = 0.3 * np.sin(np.outer(t * 1e-9, [0.2, 0.3, 0.5]))  # slow vehicle motion
    omega = motion + 3.0 * spec.gyro_sigma * rng.standard_normal((n, 3))
    f = np.array([0.0, 0.0, -9.81]) + 0.5 * spec.accel_sigma * rng.standard_normal((n, 3))
    measured = measured_imu_noise(ImuSamples(t, f, omega), config)
    assert measured == pytest.approx((3.0, 0.5), rel=0.05)


def test_scaled_inputs_scale_the_config_and_the_reports_covariances() -> None:
    from tests.ekf.synthetic import static_mission

    config = falcon_config()
    data = static_mission(config, duration_s=2.0)
    scales = NoiseScales(gyro=2.0, accel=3.0, dvl=4.0, mag=5.0, depth=6.0)
    scaled_data, scaled = scaled_inputs(data, config, scales)
    imu, base = scaled.sensors.imu, config.sensors.imu
    assert imu.gyro_noise_density == pytest.approx(2.0 * base.gyro_noise_density)
    assert imu.accel_noise_density == pytest.approx(3.0 * base.accel_noise_density)
    assert scaled.sensors.dvl is not None and config.sensors.dvl is not None
    assert scaled.sensors.dvl.noise_sigma == pytest.approx(4.0 * config.sensors.dvl.noise_sigma)
    if data.dvl is not None and scaled_data.dvl is not None:
        np.testing.assert_allclose(scaled_data.dvl.cov_dvl, 16.0 * data.dvl.cov_dvl)


def _error_m(out: Path, folder: Path) -> float:
    estimate = read_trajectory_csv(out / "trajectory.csv")
    truth = read_tum(folder / "truth.tum")
    reference = np.array([np.interp(estimate.t_ns, truth.t_ns, truth.p_n[:, i]) for i in (0, 1)])
    return float(np.sqrt(np.mean(np.sum((estimate.p_n[:, :2] - reference.T) ** 2, axis=1))))


def _run(folder: Path, config: Path, out: Path, *extra: str) -> tuple[dict[str, Any], str, float]:
    args = ["reconstruct", str(folder / "mission"), "--config", str(config), "--no-report"]
    result = CliRunner().invoke(main, [*args, "-q", *extra, "-o", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    return summary, result.stderr, _error_m(out, folder)


@pytest.mark.slow
def test_ten_times_the_configured_imu_noise(tmp_path: Path) -> None:
    """The IMU's real noise is 10x its configured one: the verdict names it; with the adapted
    scales the DVL rejections fall under 10 % and the error is within 1.5x of the run
    configured with the true noise."""
    clean = tmp_path / "clean"
    write_mission(clean, "lake-transect", seed=2, duration_s=120.0)
    nominal = load_config(clean / "config.toml")
    imu = nominal.sensors.imu
    noisy_imu = dataclasses.replace(
        imu,
        gyro_noise_density=FACTOR * imu.gyro_noise_density,
        accel_noise_density=FACTOR * imu.accel_noise_density,
    )
    noisy_config = dataclasses.replace(
        nominal, sensors=dataclasses.replace(nominal.sensors, imu=noisy_imu)
    )
    noisy = tmp_path / "noisy"
    write_mission(noisy, "lake-transect", seed=2, duration_s=120.0, config=noisy_config)

    true_config = tmp_path / "true-noise.toml"  # the noise the recording really has
    true_config.write_text(tomli_w.dumps(config_to_toml_dict(noisy_config)))
    right, _, right_error = _run(noisy, true_config, tmp_path / "right")
    assert right["verdict"]["status"] == "ok"
    wrong, stderr, _ = _run(noisy, clean / "config.toml", tmp_path / "wrong")
    assert wrong["verdict"]["status"] != "ok"
    assert {"gyro_noise", "accel_noise"} <= {r["check"] for r in wrong["verdict"]["reasons"]}
    assert "--adapt-noise" in stderr
    adapted, _, adapted_error = _run(noisy, clean / "config.toml", tmp_path / "a", "--adapt-noise")
    assert adapted["verdict"]["status"] == "ok", adapted["verdict"]["reasons"]
    assert adapted["verdict"]["checks"]["dvl_rejected"] < 0.10
    assert adapted["noise_scales"]["gyro"] == pytest.approx(FACTOR, rel=0.2)
    assert adapted_error <= 1.5 * right_error
    calibration = json.loads((tmp_path / "a" / "calibration.json").read_text())
    assert calibration["noise_scales"] == adapted["noise_scales"]
