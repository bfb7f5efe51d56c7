"""ROS 2 bags written without the definition of a custom DVL type: --msg-dir supplies it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.bag import inspect_bags, read_mission
from smoother.cli import main
from smoother.errors import BagError
from smoother.rotations import R_FLU_FRD
from smoother.streams import SensorData
from tests.bag.bagkit import (
    MSG_DIR,
    Message,
    MessageMaker,
    bag_path,
    config_with,
    nav_mission,
    write_bag,
)

UUV_DVL = "uuv_sensor_ros_plugins_msgs/msg/DVL"
TOPICS = {
    "imu": {"topic": "/imu/data"},
    "dvl": {"topic": "/rexrov/dvl", "type": UUV_DVL},
}


def _uuv_bag(tmp_path: Path, fmt: str, *, without: list[str]) -> tuple[Path, SensorData]:
    maker = MessageMaker(fmt)
    messages, expected = nav_mission(maker, duration_s=1.0)
    imu = [m for m in messages if m.topic == "/imu/data"]
    assert expected.dvl is not None
    cov = np.diag([1e-4, 2e-4, 3e-4])
    dvl = [
        Message(
            "/rexrov/dvl",
            UUV_DVL,
            int(t) + 1_000_000,
            maker.uuv_dvl(int(t), np.diag(R_FLU_FRD) * v, cov, 4.5, [5.0, 5.1, 5.2, 5.3]),
        )
        for t, v in zip(expected.dvl.t_ns, expected.dvl.v_dvl, strict=True)
    ]
    path = write_bag(bag_path(tmp_path, fmt), fmt, imu + dvl, without_definitions=without)
    return path, expected


@pytest.mark.parametrize("fmt", ["sqlite3", "mcap"])
def test_missing_definition_fails_clearly_and_msg_dir_fixes_it(tmp_path, fmt):
    path, expected = _uuv_bag(
        tmp_path, fmt, without=[UUV_DVL, "uuv_sensor_ros_plugins_msgs/msg/DVLBeam"]
    )
    config = config_with(TOPICS)
    with pytest.raises(BagError) as err:
        read_mission([path], config)
    message = str(err.value)
    assert "no definition of uuv_sensor_ros_plugins_msgs/msg/DVL" in message
    assert "--msg-dir DIR with DIR/uuv_sensor_ros_plugins_msgs/msg/DVL.msg" in message
    assert "\n" not in message

    mission = read_mission([path], config, msg_dir=MSG_DIR)
    dvl = mission.data.dvl
    assert dvl is not None and expected.dvl is not None
    np.testing.assert_array_equal(dvl.t_ns, expected.dvl.t_ns)
    np.testing.assert_allclose(dvl.v_dvl, expected.dvl.v_dvl, atol=1e-12)
    np.testing.assert_allclose(dvl.cov_dvl[0], R_FLU_FRD @ np.diag([1e-4, 2e-4, 3e-4]) @ R_FLU_FRD)
    np.testing.assert_allclose(dvl.altitude, 4.5)
    np.testing.assert_allclose(dvl.beam_ranges[0], [5.0, 5.1, 5.2, 5.3])


def _beam_link_orientations(
    directions_flu: np.ndarray, *, plugin_form: bool
) -> list[tuple[float, float, float, float]]:
    """Orientations whose +x axis is each direction: the plugin's (axis, cos(angle / 2))
    form, or a unit quaternion (x, y, z, w)."""
    out = []
    for d in directions_flu:
        axis = np.cross([1.0, 0.0, 0.0], d)
        angle = float(np.arccos(np.clip(d[0], -1.0, 1.0)))
        axis = axis / np.linalg.norm(axis)
        if plugin_form:
            out.append((*axis.tolist(), float(np.cos(angle / 2))))
        else:
            out.append((*(axis * np.sin(angle / 2)).tolist(), float(np.cos(angle / 2))))
    return out


@pytest.mark.parametrize("plugin_form", [True, False], ids=["axis and cos", "unit quaternion"])
def test_the_beam_directions_come_from_the_beam_poses(tmp_path, plugin_form):
    """Four beams 22.5 deg from down at azimuths 45 + k 90 deg (DVL link frame, FLU):
    ``beam_unit_dvl`` is their direction in FRD axes, whichever way the pose is written."""
    tilt = np.deg2rad(22.5)
    azimuth = np.deg2rad([45.0, 135.0, 225.0, 315.0])
    directions_flu = np.stack(
        [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.full(4, np.cos(tilt))],
        axis=1,
    )
    maker = MessageMaker("mcap")
    messages, expected = nav_mission(maker, duration_s=1.0)
    imu = [m for m in messages if m.topic == "/imu/data"]
    assert expected.dvl is not None
    orientations = _beam_link_orientations(directions_flu, plugin_form=plugin_form)
    dvl = [
        Message(
            "/rexrov/dvl",
            UUV_DVL,
            int(t) + 1_000_000,
            maker.uuv_dvl(
                int(t),
                np.diag(R_FLU_FRD) * v,
                np.eye(3) * 1e-4,
                4.5,
                [5.0] * 4,
                orientations_xyzw=orientations,
            ),
        )
        for t, v in zip(expected.dvl.t_ns, expected.dvl.v_dvl, strict=True)
    ]
    path = write_bag(bag_path(tmp_path, "mcap"), "mcap", imu + dvl, without_definitions=[])
    dvl_read = read_mission([path], config_with(TOPICS)).data.dvl
    assert dvl_read is not None and dvl_read.beam_unit_dvl is not None
    np.testing.assert_allclose(dvl_read.beam_unit_dvl, directions_flu @ R_FLU_FRD.T, atol=1e-9)


def test_a_bag_without_any_definition_uses_standard_types_and_the_msg_dir(tmp_path):
    """A bag recorded before ROS 2 Iron stores no definitions at all."""
    everything = [
        "sensor_msgs/msg/Imu",
        "std_msgs/msg/Header",
        UUV_DVL,
        "uuv_sensor_ros_plugins_msgs/msg/DVLBeam",
    ]
    path, expected = _uuv_bag(tmp_path, "sqlite3", without=everything)
    mission = read_mission([path], config_with(TOPICS), msg_dir=MSG_DIR)
    assert expected.dvl is not None and mission.data.dvl is not None
    np.testing.assert_array_equal(mission.data.dvl.t_ns, expected.dvl.t_ns)
    np.testing.assert_allclose(mission.data.imu.f_imu, expected.imu.f_imu, atol=1e-12)


def test_inspect_reports_the_missing_definition_and_the_cli_takes_msg_dir(tmp_path):
    path, _ = _uuv_bag(tmp_path, "mcap", without=[UUV_DVL])
    result = inspect_bags([path])
    assert [f.check.value for f in result.report.failures] == ["missing_definition"]
    runner = CliRunner()
    ok = runner.invoke(main, ["inspect", str(path), "--msg-dir", str(MSG_DIR), "--json"])
    assert ok.exit_code == 0, ok.output
    assert '"navigable": true' in ok.output


def test_msg_dir_mistakes_are_one_line_errors(tmp_path):
    path, _ = _uuv_bag(tmp_path, "sqlite3", without=[UUV_DVL])
    config = config_with(TOPICS)
    with pytest.raises(BagError, match="no such folder"):
        read_mission([path], config, msg_dir=tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match=r"no \.msg files found"):
        read_mission([path], config, msg_dir=tmp_path / "empty")
    broken = tmp_path / "broken" / "pkg" / "msg"
    broken.mkdir(parents=True)
    (broken / "Bad.msg").write_text("float64[[ x\n")
    with pytest.raises(BagError, match=r"Bad\.msg: not a valid \.msg definition"):
        read_mission([path], config, msg_dir=tmp_path / "broken")
