"""The simulator's identification data: a truth vehicle with coefficients off the configured
ones, the pilot's thrust legs, and magnetometer calibration recordings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.config.magnetometer import load_magnetometer_config
from smoother.errors import ScenarioError
from smoother.simulate import run_scenario
from smoother.simulate.mag_dance import Iron, write_dance
from smoother.simulate.mission import default_config
from smoother.simulate.scenarios import Hold, Thrust, get_scenario
from smoother.simulate.truth_vehicle import CoefficientOffsets, truth_vehicle


def test_offsets_are_drawn_in_range_and_reproducibly() -> None:
    offsets = CoefficientOffsets.drawn(3, 0.2, 0.4)
    assert offsets == CoefficientOffsets.drawn(3, 0.2, 0.4)
    values = np.abs(np.concatenate([offsets.added_mass, offsets.linear_damping]))
    assert np.all((values >= 0.2) & (values <= 0.4))
    vehicle = default_config().vehicle
    truth = truth_vehicle(vehicle, offsets)
    np.testing.assert_allclose(
        truth.linear_damping, vehicle.linear_damping * (1.0 + np.array(offsets.linear_damping))
    )
    assert truth.r_b_cb[2] == pytest.approx(vehicle.r_b_cb[2] * (1.0 + offsets.cb_height))
    with pytest.raises(ScenarioError, match="LOW:HIGH"):
        CoefficientOffsets.drawn(1, 0.4, 0.2)


def test_the_truth_vehicle_is_recorded_and_flown() -> None:
    offsets = CoefficientOffsets.drawn(1, 0.2, 0.4)
    sim = run_scenario("identification", seed=1, duration_s=20.0, truth_offsets=offsets)
    recorded = sim.info["truth_vehicle"]
    assert recorded["offsets"] == offsets.to_json()
    expected = truth_vehicle(sim.config.vehicle, offsets).quadratic_damping
    np.testing.assert_allclose(recorded["quadratic_damping"], expected)
    assert sim.config.vehicle.quadratic_damping.tolist() == [140.0, 200.0, 250.0, 10.0, 10.0, 80.0]


def test_a_thrust_leg_gives_the_pilots_force() -> None:
    """A surge step at 45 % of the reach settles where the drag balances it."""
    scenario = get_scenario("identification")
    legs: list[Hold | Thrust] = [
        Hold(duration_s=2.0, depth=4.0),
        Thrust(duration_s=40.0, surge=0.45, sway=0.0, depth=4.0),
    ]
    from dataclasses import replace

    sim = run_scenario(
        replace(scenario, legs=lambda cycle: legs),
        seed=2,
        duration_s=40.0,
        mismatch=False,
        perfect_sensors=True,
    )
    vehicle = sim.config.vehicle
    u = float(sim.truth.v_b[-1, 0] - sim.truth.c_n[-1, 0])  # heading north
    reach = 4 * 126.97 * np.cos(np.pi / 4)  # four horizontals at saturation
    drag = vehicle.linear_damping[0] * u + vehicle.quadratic_damping[0] * u * u
    assert drag == pytest.approx(0.45 * reach, rel=0.02)
    with pytest.raises(ScenarioError, match="fractions"):
        Thrust(duration_s=1.0, surge=1.5, sway=0.0, depth=1.0)


def test_a_dance_recording_holds_only_the_magnetometer(tmp_path: Path) -> None:
    config = default_config()
    assert config.sensors.mag is not None
    iron = Iron.drawn(2, 0.5, 0.2, 50e-6)
    assert np.linalg.norm(iron.hard_iron) == pytest.approx(25e-6)
    assert np.max(np.abs(np.linalg.eigvalsh(iron.soft_iron) - 1.0)) == pytest.approx(0.2)
    bag = write_dance(
        tmp_path / "dance", "mag-dance-yaw", seed=2, config=config, iron=iron, duration_s=20.0
    )
    assert bag.is_dir()
    loaded = load_magnetometer_config(tmp_path / "dance" / "config.toml")
    assert loaded.complete is None and loaded.imu is None
    assert set(loaded.topics) == {"magnetometer"}
    truth = json.loads((tmp_path / "dance" / "scenario.json").read_text())
    np.testing.assert_allclose(truth["magnetometer"]["hard_iron_T"], iron.hard_iron)


def test_simulate_writes_dances_and_rejects_bad_offsets(tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "d"
    result = runner.invoke(
        main,
        [
            "simulate",
            "--scenario",
            "mag-dance",
            "--seed",
            "1",
            "--duration",
            "15",
            "--iron",
            "0.3:0.1",
            "--with-imu",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    loaded = load_magnetometer_config(out / "config.toml")
    assert loaded.imu is not None and set(loaded.topics) == {"magnetometer", "imu"}
    bad = runner.invoke(
        main,
        [
            "simulate",
            "--scenario",
            "identification",
            "--seed",
            "1",
            "--truth-offsets",
            "0.2",
            "-o",
            str(tmp_path / "x"),
        ],
    )
    assert bad.exit_code == 1 and "--truth-offsets '0.2': give LOW:HIGH" in bad.output
