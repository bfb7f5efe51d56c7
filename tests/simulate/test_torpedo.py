"""The torpedo AUV scenario: a fin-steered vehicle flies its lines, and its recording (the IMU's
AHRS orientation without a magnetometer topic, dvl_msgs DVL and DVLDR, one controller message)
reads back, with its own definitions, as the in-memory simulation."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from smoother.bag import read_mission
from smoother.config.loader import load_config
from smoother.quaternions import yaw
from smoother.simulate import BagFormat, run_scenario
from smoother.simulate.recording import write_mission
from smoother.simulate.recording_options import CommandMessage, HeadingTopics, Recording

DURATION_S = 30.0
SEED = 6


@pytest.mark.parametrize("bag_format", [BagFormat.ROS1, BagFormat.ROS2_MCAP])
def test_the_torpedo_recording_reads_back_as_the_simulation(
    tmp_path: Path, bag_format: BagFormat
) -> None:
    sim = run_scenario("torpedo-survey", seed=SEED, duration_s=DURATION_S)
    summary = write_mission(
        tmp_path / "out", "torpedo-survey", seed=SEED, duration_s=DURATION_S, bag_format=bag_format
    )
    assert set(summary.message_counts) == {
        "/imu/data",
        "/dvl/data",
        "/dvl/position",
        "/pressure",
        "/controller/command",
    }
    config = load_config(summary.folder / "config.toml")
    assert config.vehicle.name == "remus100" and len(config.vehicle.fins) == 4
    assert config.origin is not None and config.origin.magnetic_declination_deg == pytest.approx(
        4.03, abs=0.01
    )
    read = read_mission([summary.bag], config).data  # no --msg-dir: the bag carries them
    expected = sim.sensor_data
    assert read.mag is None and expected.mag is None
    for name in ("imu", "dvl", "depth", "thrusters", "ahrs", "fins"):
        ours, theirs = getattr(read, name), getattr(expected, name)
        assert ours is not None and theirs is not None, name
        for field in dataclasses.fields(ours):
            value, simulated = getattr(ours, field.name), getattr(theirs, field.name)
            if simulated is None:  # a per-stream field neither side carries
                assert value is None, (name, field.name)
                continue
            np.testing.assert_allclose(value, simulated, atol=1e-12, err_msg=name)


def test_the_fin_autopilot_holds_the_line_and_the_depth() -> None:
    sim = run_scenario("torpedo-survey", seed=1, duration_s=120.0, perfect_sensors=True)
    truth = sim.truth
    cruising = (truth.t_ns - truth.t_ns[0]) > 40e9
    assert np.all(np.abs(truth.p_n[cruising, 2] - 10.0) < 0.3)  # depth
    assert np.abs(truth.p_n[cruising, 0]).max() < 1.0  # the first line runs east at north 0
    heading = np.degrees(yaw(truth.q_nb_wxyz[cruising]))
    assert np.all(np.abs(heading - 90.0) < 15.0)
    assert np.median(truth.v_b[cruising, 0]) == pytest.approx(1.5, abs=0.05)
    fins = truth.inputs[:, 1:]
    assert np.abs(fins).max() <= 13.6 + 1e-9


def test_a_fin_vehicle_with_array_commands_and_a_magnetometer() -> None:
    recording = Recording(heading=HeadingTopics.MAGNETOMETER, commands=CommandMessage.ARRAY)
    sim = run_scenario("torpedo-survey", seed=2, duration_s=10.0, recording=recording)
    data = sim.sensor_data
    assert data.mag is not None and data.ahrs is None
    assert data.thrusters is not None and data.thrusters.u.shape[1] == 1
    assert data.fins is not None and data.fins.angle.shape[1] == 4
    assert sim.config.topics["fins"].topic == "/fins/input"


def test_the_model_replay_with_the_fins_follows_the_truth_vehicle() -> None:
    """The truth equal to the model, no current: replayed from the recorded propeller and
    fins, the model's surge speed is the truth's; without the fins' drag and lift it is
    not."""
    from smoother.evaluation.model_replay import replay_model
    from smoother.simulate.scenarios import SCENARIOS, Current

    scenario = dataclasses.replace(SCENARIOS["torpedo-survey"], current=Current())
    sim = run_scenario(scenario, seed=1, duration_s=30.0, perfect_sensors=True, mismatch=False)
    data = sim.sensor_data
    assert data.thrusters is not None
    errors = []
    for fins in (data.fins, None):
        replay = replay_model(
            sim.config.vehicle, data.thrusters, q0_nb_wxyz=sim.truth.q_nb_wxyz[0], fins=fins
        )
        inside = replay.t_ns <= sim.truth.t_ns[-1]
        truth = sim.truth.at(replay.t_ns[inside])
        errors.append(float(np.sqrt(np.mean((replay.nu_r[inside, 0] - truth.v_b[:, 0]) ** 2))))
    assert errors[0] < 1e-6  # the same dynamics, fins included, integrated alike
    assert errors[1] > 0.01
