"""Recordings read back through rosbags with the expected topics, types, counts and stamps."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from smoother.config.loader import load_config
from smoother.rotations import R_FLU_FRD
from smoother.simulate import BagFormat, DvlMessage, run_scenario
from smoother.simulate.messages import A50_MSG_DEFINITIONS, make_typestore
from smoother.simulate.recording import write_mission
from smoother.tum import read_tum

DURATION_S = 20.0
SEED = 4


def _read(bag: Path, a50: bool = False) -> dict[str, list[tuple[int, Any]]]:
    """Messages per topic as (log time, message)."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([bag]) as reader:
        if a50:
            from rosbags.typesys import get_types_from_msg

            types: dict[str, object] = {}
            for name, text in A50_MSG_DEFINITIONS.items():
                types.update(get_types_from_msg(text, name))
            reader.typestore.register(types)  # type: ignore[arg-type]
        for connection, log_ns, raw in reader.messages():
            out.setdefault(connection.topic, []).append(
                (log_ns, reader.deserialize(raw, connection.msgtype))
            )
        types_by_topic = {c.topic: c.msgtype for c in reader.connections}
    out["__types__"] = [(0, types_by_topic)]
    return out


def _stamp(msg: Any) -> int:
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@pytest.mark.parametrize("bag_format", list(BagFormat))
def test_every_format_reads_back_as_the_in_memory_simulation(
    tmp_path: Path, bag_format: BagFormat
) -> None:
    sim = run_scenario("lake-transect", seed=SEED, duration_s=DURATION_S)
    summary = write_mission(
        tmp_path / "out", "lake-transect", seed=SEED, duration_s=DURATION_S, bag_format=bag_format
    )
    assert summary.bag.exists()
    messages = _read(summary.bag)
    types = messages.pop("__types__")[0][1]
    assert types == {
        "/imu/data": "sensor_msgs/msg/Imu",
        "/imu/mag": "sensor_msgs/msg/MagneticField",
        "/dvl/twist": "geometry_msgs/msg/TwistWithCovarianceStamped",
        "/pressure": "sensor_msgs/msg/FluidPressure",
        "/thrusters/input": "std_msgs/msg/Float64MultiArray",
    }
    data = sim.sensor_data
    assert data.dvl is not None and data.mag is not None and data.depth is not None
    assert data.thrusters is not None
    imu = messages["/imu/data"]
    assert len(imu) == len(data.imu)
    assert [_stamp(m) for _, m in imu] == data.imu.t_ns.tolist()
    omega = np.array(
        [[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for _, m in imu]
    )
    assert np.array_equal(omega @ R_FLU_FRD.T, data.imu.omega_imu)
    first = imu[0][1]
    assert first.header.frame_id == "imu_link"
    assert first.orientation_covariance[0] == -1.0
    spec = sim.config.sensors.imu
    assert first.angular_velocity_covariance[0] == pytest.approx(spec.gyro_sigma**2)
    imu_delay = np.array([log - _stamp(m) for log, m in imu]) * 1e-9
    assert np.all((imu_delay >= 0.002) & (imu_delay <= 0.003))

    dvl = messages["/dvl/twist"]
    assert [_stamp(m) for _, m in dvl] == data.dvl.t_ns.tolist()
    dvl_delay = np.array([log - _stamp(m) for log, m in dvl]) * 1e-9
    assert np.all((dvl_delay >= 0.030) & (dvl_delay <= 0.060))
    cov = np.array(dvl[0][1].twist.covariance).reshape(6, 6)
    assert np.allclose(np.diag(cov), [0.01**2] * 3 + [-1.0] * 3)

    pressure = messages["/pressure"]
    assert [_stamp(m) for _, m in pressure] == data.depth.t_ns.tolist()
    sensor_depth = 3.0 + 0.2  # the Falcon's pressure sensor sits 0.2 m below the origin
    assert pressure[0][1].fluid_pressure == pytest.approx(
        101325.0 + 9810.0 * sensor_depth, abs=100.0
    )

    thrusters = messages["/thrusters/input"]
    offset = sim.config.topics["thrusters"].time_offset_ns
    assert [log + offset for log, _ in thrusters] == data.thrusters.t_ns.tolist()
    u = np.array([m.data for _, m in thrusters])
    assert np.array_equal(u, data.thrusters.u)
    assert len(messages["/imu/mag"]) == len(data.mag)

    logs = [log for topic in messages.values() for log, _ in topic]
    assert len(logs) == sum(summary.message_counts.values())


def test_same_seed_gives_identical_bytes(tmp_path: Path) -> None:
    for bag_format in BagFormat:
        folders = []
        for run in ("a", "b"):
            folder = tmp_path / run / bag_format.value
            write_mission(folder, "lake-transect", seed=9, duration_s=5.0, bag_format=bag_format)
            folders.append(folder)
        files = sorted(p.relative_to(folders[0]) for p in folders[0].rglob("*") if p.is_file())
        assert len(files) >= 5
        for name in files:
            assert (folders[0] / name).read_bytes() == (folders[1] / name).read_bytes(), name
    other = tmp_path / "other"
    write_mission(other, "lake-transect", seed=10, duration_s=5.0)
    assert (other / "mission" / "mission.mcap").read_bytes() != (
        tmp_path / "a" / "ros2-mcap" / "mission" / "mission.mcap"
    ).read_bytes()


def test_side_files_describe_the_recording(tmp_path: Path) -> None:
    sim = run_scenario("lake-transect", seed=SEED, duration_s=DURATION_S)
    folder = tmp_path / "out"
    write_mission(folder, "lake-transect", seed=SEED, duration_s=DURATION_S)
    config = load_config(folder / "config.toml")
    assert config.topics == sim.config.topics
    text = (folder / "config.toml").read_text()
    assert "# MTi-100 datasheet" in text  # the packaged Falcon's words and comments
    assert "inertia_cg = [5.17, 9.06, 8.27]" in text
    assert len(text.splitlines()) < 150
    for loaded, simulated in zip(
        config.vehicle.thrusters, sim.config.vehicle.thrusters, strict=True
    ):
        assert loaded.name == simulated.name
        assert np.allclose(loaded.position_b, simulated.position_b)
        assert loaded.force_coefficients == simulated.force_coefficients
    assert config.sensors.imu.gyro_noise_density == pytest.approx(
        sim.config.sensors.imu.gyro_noise_density
    )
    tum = read_tum(folder / "truth.tum")
    assert np.all(np.diff(tum.t_ns) == 50_000_000)  # 20 Hz
    assert tum.t_ns[-1] == sim.truth.t_ns[-1]
    truth = sim.truth.at(tum.t_ns)
    assert np.abs(tum.p_n - truth.p_n).max() < 2e-6
    assert np.abs(np.abs(np.sum(tum.q_nb_wxyz * truth.q_nb_wxyz, axis=1)) - 1).max() < 1e-8
    header = (folder / "truth.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t_ns", "p_n_north_m", "p_n_east_m", "p_n_down_m"]
    assert header[-1] == "force_vertical_N"
    table = np.loadtxt(folder / "truth.csv", delimiter=",", skiprows=1)
    assert table.shape == (len(tum.t_ns), len(header))
    assert np.allclose(table[:, 11:14], truth.v_b, atol=2e-6)
    info = json.loads((folder / "scenario.json").read_text())
    assert info["scenario"] == "lake-transect" and info["seed"] == SEED
    assert info["bag_format"] == "ros2-mcap"
    assert info["dvl"]["scale_error"] == sim.info["dvl"]["scale_error"]
    assert info["imu"]["gyro_bias_turn_on_rad_s"] == sim.info["imu"]["gyro_bias_turn_on_rad_s"]
    assert "hydronav_version" in info and info["mismatch"]["thruster_time_constant_s"] == 0.055


def test_a50_recording_flags_invalid_reports(tmp_path: Path) -> None:
    sim = run_scenario("lake-transect", seed=5, duration_s=DURATION_S, dvl_message=DvlMessage.A50)
    summary = write_mission(
        tmp_path / "out",
        "lake-transect",
        seed=5,
        duration_s=DURATION_S,
        bag_format=BagFormat.ROS1,
        dvl_message=DvlMessage.A50,
    )
    messages = _read(summary.bag, a50=True)
    assert messages.pop("__types__")[0][1]["/dvl/data"] == "waterlinked_a50_ros_driver/msg/DVL"
    reports = [m for _, m in messages["/dvl/data"]]
    assert sim.sensor_data.dvl is not None
    assert len(reports) == len(sim.sensor_data.dvl)
    valid = np.array([r.velocity_valid for r in reports])
    assert np.array_equal(valid, sim.sensor_data.dvl.valid) and not valid.all()
    altitude = np.array([r.altitude for r in reports])
    assert np.all(altitude[~valid] == -1.0) and np.all(altitude[valid] > 0.0)
    assert all(len(r.beams) == 4 for r in reports)
    assert reports[0].form == "json_v3"


def test_typestores_know_the_a50_message() -> None:
    for ros1 in (True, False):
        assert "waterlinked_a50_ros_driver/msg/DVL" in make_typestore(ros1).types
