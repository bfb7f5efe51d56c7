"""Test bags written with rosbags' own writers in a temporary folder (no binary fixtures).

``MessageMaker`` builds messages of one format (ROS 1 Noetic or ROS 2 Humble
types plus the driver messages in ``tests/bag/msgs``); ``write_bag`` writes
them as a ROS 1 bag, a ROS 2 sqlite3 or a ROS 2 mcap bag, optionally without
the definitions of some types (as recorders without the driver's package
write them); ``nav_mission`` gives the messages of a short synthetic mission
together with the streams ingestion must produce from them.
"""

from __future__ import annotations

import copy
import dataclasses
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin, storage_mcap
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from smoother.config.model import Config
from smoother.config.topics import parse_topics
from smoother.rotations import R_FLU_FRD
from smoother.streams import (
    DepthSamples,
    DvlSamples,
    ImuSamples,
    MagSamples,
    SensorData,
    ThrusterInputs,
)
from tests.vehicle_fixtures import falcon_config

MSG_DIR = Path(__file__).parent / "msgs"
FORMATS = ("ros1", "sqlite3", "mcap")
NS = 1_000_000_000
#: Start of the synthetic missions (2024-01-01T00:00:00Z), ns.
EPOCH_NS = 1_704_067_200 * NS


def custom_types() -> dict[str, Any]:
    """The driver message definitions of tests/bag/msgs."""
    types: dict[str, Any] = {}
    for path in sorted(MSG_DIR.glob("*/msg/*.msg")):
        types.update(
            get_types_from_msg(path.read_text(), f"{path.parent.parent.name}/msg/{path.stem}")
        )
    return types


def typestore(fmt: str) -> Typestore:
    """Standard types of the format's ROS version plus the driver messages."""
    store = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    store.register(custom_types())
    return store


@dataclass(frozen=True)
class Message:
    """One message to write: topic, type, log time (ns) and the message object."""

    topic: str
    msgtype: str
    log_ns: int
    msg: Any


class MessageMaker:
    """Builds messages of one bag format."""

    def __init__(self, fmt: str) -> None:
        self.fmt = fmt
        self.ros1 = fmt == "ros1"
        self.ts = typestore(fmt)
        self._seq = 0

    def new(self, msgtype: str, **fields: Any) -> Any:
        return self.ts.types[msgtype](**fields)

    def header(self, t_ns: int, frame_id: str = "base_link") -> Any:
        stamp = self.new("builtin_interfaces/msg/Time", sec=t_ns // NS, nanosec=t_ns % NS)
        if self.ros1:
            self._seq += 1
            return self.new("std_msgs/msg/Header", seq=self._seq, stamp=stamp, frame_id=frame_id)
        return self.new("std_msgs/msg/Header", stamp=stamp, frame_id=frame_id)

    def vector3(self, v: Sequence[float] | np.ndarray) -> Any:
        return self.new("geometry_msgs/msg/Vector3", x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def imu(
        self,
        t_ns: int,
        omega: Sequence[float] | np.ndarray,
        f: Sequence[float] | np.ndarray,
        *,
        frame_id: str = "imu_link",
        angular_cov0: float = 1e-6,
        linear_cov0: float = 1e-4,
    ) -> Any:
        angular = np.zeros(9)
        angular[0] = angular_cov0
        linear = np.zeros(9)
        linear[0] = linear_cov0
        orientation = np.zeros(9)
        orientation[0] = -1.0
        return self.new(
            "sensor_msgs/msg/Imu",
            header=self.header(t_ns, frame_id),
            orientation=self.new("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=orientation,
            angular_velocity=self.vector3(omega),
            angular_velocity_covariance=angular,
            linear_acceleration=self.vector3(f),
            linear_acceleration_covariance=linear,
        )

    def mag(self, t_ns: int, m: Sequence[float]) -> Any:
        return self.new(
            "sensor_msgs/msg/MagneticField",
            header=self.header(t_ns, "imu_link"),
            magnetic_field=self.vector3(m),
            magnetic_field_covariance=np.zeros(9),
        )

    def twist_cov(self, t_ns: int, v: Sequence[float], cov3: np.ndarray) -> Any:
        cov = -np.eye(6)
        cov[:3, :3] = cov3
        twist = self.new(
            "geometry_msgs/msg/Twist", linear=self.vector3(v), angular=self.vector3((0, 0, 0))
        )
        return self.new(
            "geometry_msgs/msg/TwistWithCovarianceStamped",
            header=self.header(t_ns, "dvl_link"),
            twist=self.new(
                "geometry_msgs/msg/TwistWithCovariance", twist=twist, covariance=cov.ravel()
            ),
        )

    def twist(self, t_ns: int, v: Sequence[float]) -> Any:
        twist = self.new(
            "geometry_msgs/msg/Twist", linear=self.vector3(v), angular=self.vector3((0, 0, 0))
        )
        return self.new(
            "geometry_msgs/msg/TwistStamped", header=self.header(t_ns, "dvl_link"), twist=twist
        )

    def a50(
        self,
        t_ns: int,
        v: Sequence[float],
        *,
        altitude: float,
        valid: bool,
        distances: Sequence[float],
        beam_valid: Sequence[bool],
    ) -> Any:
        beams = [
            self.new(
                "waterlinked_a50_ros_driver/msg/DVLBeam",
                id=i,
                velocity=0.0,
                distance=float(d),
                rssi=-40.0,
                nsd=-90.0,
                valid=bool(ok),
            )
            for i, (d, ok) in enumerate(zip(distances, beam_valid, strict=True))
        ]
        return self.new(
            "waterlinked_a50_ros_driver/msg/DVL",
            header=self.header(t_ns, "dvl_link"),
            time=100.0,
            velocity=self.vector3(v),
            fom=0.001,
            altitude=float(altitude),
            beams=beams,
            velocity_valid=bool(valid),
            status=0,
            form="json_v3",
        )

    def uuv_dvl(
        self,
        t_ns: int,
        v: Sequence[float],
        cov9: np.ndarray,
        altitude: float,
        ranges: Sequence[float],
        *,
        orientations_xyzw: Sequence[Sequence[float]] | None = None,
    ) -> Any:
        """``orientations_xyzw``: each beam's pose orientation as the message holds it
        (identity when not given)."""
        orientations = orientations_xyzw or [(0.0, 0.0, 0.0, 1.0)] * len(ranges)
        beams = [
            self.new(
                "uuv_sensor_ros_plugins_msgs/msg/DVLBeam",
                range=float(r),
                range_covariance=0.01,
                velocity=0.0,
                velocity_covariance=0.01,
                pose=self.new(
                    "geometry_msgs/msg/PoseStamped",
                    header=self.header(t_ns, f"dvl_beam_{i}_link"),
                    pose=self.new(
                        "geometry_msgs/msg/Pose",
                        position=self.new("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.0),
                        orientation=self.new(
                            "geometry_msgs/msg/Quaternion",
                            **dict(zip("xyzw", (float(c) for c in q), strict=True)),
                        ),
                    ),
                ),
            )
            for i, (r, q) in enumerate(zip(ranges, orientations, strict=True))
        ]
        return self.new(
            "uuv_sensor_ros_plugins_msgs/msg/DVL",
            header=self.header(t_ns, "dvl_link"),
            velocity=self.vector3(v),
            velocity_covariance=np.asarray(cov9, dtype=float).ravel(),
            altitude=float(altitude),
            beams=beams,
        )

    def marine_dvl(
        self,
        t_ns: int,
        v: Sequence[float],
        cov9: np.ndarray,
        *,
        altitude: float,
        mode: int,
        velocities_valid: bool,
        ranges_valid: bool,
        ranges: Sequence[float],
    ) -> Any:
        return self.new(
            "marine_acoustic_msgs/msg/Dvl",
            header=self.header(t_ns, "dvl_link"),
            velocity_mode=mode,
            dvl_type=1,
            velocity=self.vector3(v),
            velocity_covar=np.asarray(cov9, dtype=float).ravel(),
            altitude=float(altitude),
            course_gnd=0.0,
            speed_gnd=0.0,
            num_good_beams=4,
            sound_speed=1500.0,
            beam_ranges_valid=ranges_valid,
            beam_velocities_valid=velocities_valid,
            beam_unit_vec=[self.vector3((0, 0, 1)) for _ in range(4)],
            range=np.asarray(ranges, dtype=float),
            range_covar=np.zeros(4, dtype=np.float32),
            beam_quality=np.zeros(4, dtype=np.float32),
            beam_velocity=np.zeros(4, dtype=np.float32),
            beam_velocity_covar=np.zeros(4, dtype=np.float32),
        )

    def pressure(self, t_ns: int, p: float) -> Any:
        return self.new(
            "sensor_msgs/msg/FluidPressure",
            header=self.header(t_ns, "pressure_link"),
            fluid_pressure=float(p),
            variance=0.0,
        )

    def float64(self, value: float) -> Any:
        return self.new("std_msgs/msg/Float64", data=float(value))

    def multiarray(self, values: Sequence[float]) -> Any:
        layout = self.new(
            "std_msgs/msg/MultiArrayLayout",
            dim=[
                self.new(
                    "std_msgs/msg/MultiArrayDimension",
                    label="thrusters",
                    size=len(values),
                    stride=len(values),
                )
            ],
            data_offset=0,
        )
        return self.new(
            "std_msgs/msg/Float64MultiArray", layout=layout, data=np.asarray(values, dtype=float)
        )

    def float_stamped(self, t_ns: int, value: float) -> Any:
        return self.new(
            "uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",
            header=self.header(t_ns, "thruster"),
            data=float(value),
        )

    def rcout(self, t_ns: int, channels: Sequence[int]) -> Any:
        return self.new(
            "mavros_msgs/msg/RCOut",
            header=self.header(t_ns, ""),
            channels=np.asarray(channels, dtype=np.uint16),
        )

    def image(self, t_ns: int, size: int) -> Any:
        width = size // 3
        return self.new(
            "sensor_msgs/msg/Image",
            header=self.header(t_ns, "camera"),
            height=1,
            width=width,
            encoding="rgb8",
            is_bigendian=0,
            step=3 * width,
            data=np.zeros(3 * width, dtype=np.uint8),
        )


def bag_path(folder: Path, fmt: str, name: str = "mission") -> Path:
    """A path for a bag of ``fmt`` named after ``name`` and the format."""
    return folder / (f"{name}-{fmt}.bag" if fmt == "ros1" else f"{name}-{fmt}")


@contextmanager
def _mcap_without(types: frozenset[str]) -> Iterator[None]:
    """Make rosbags' mcap writer store the schemas of ``types`` without a definition."""
    original = storage_mcap.McapWriter.add_msgtype

    def add_msgtype(self: storage_mcap.McapWriter, connection: Any) -> None:
        if connection.msgtype not in types:
            original(self, connection)
            return
        self.schemas.append(storage_mcap.Schema(len(self.schemas) + 1, connection.msgtype, "", ""))
        storage_mcap.write_schema(self.chunk.bio, self.schemas[-1])

    storage_mcap.McapWriter.add_msgtype = add_msgtype  # type: ignore[method-assign]
    try:
        yield
    finally:
        storage_mcap.McapWriter.add_msgtype = original  # type: ignore[method-assign]


def write_bag(
    path: Path,
    fmt: str,
    messages: Iterable[Message],
    *,
    without_definitions: Iterable[str] = (),
) -> Path:
    """Write ``messages`` (any order; written in log-time order) as a bag of ``fmt``."""
    store = typestore(fmt)
    ordered = sorted(messages, key=lambda m: m.log_ns)
    missing = frozenset(without_definitions)
    if fmt == "ros1":
        if missing:
            raise ValueError("ROS 1 bags always carry their definitions")
        with Ros1Writer(path) as writer:
            connections: dict[tuple[str, str], Any] = {}
            for m in ordered:
                key = (m.topic, m.msgtype)
                if key not in connections:
                    connections[key] = writer.add_connection(m.topic, m.msgtype, typestore=store)
                writer.write(connections[key], m.log_ns, store.serialize_ros1(m.msg, m.msgtype))
        return path
    plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
    with (
        _mcap_without(missing if fmt == "mcap" else frozenset()),
        Ros2Writer(path, version=9, storage_plugin=plugin) as writer,
    ):
        connections = {}
        for m in ordered:
            key = (m.topic, m.msgtype)
            if key not in connections:
                connections[key] = writer.add_connection(m.topic, m.msgtype, typestore=store)
            writer.write(connections[key], m.log_ns, store.serialize_cdr(m.msg, m.msgtype))
    if fmt == "sqlite3" and missing:
        database = next(path.glob("*.db3"))
        with sqlite3.connect(database) as db:
            db.executemany(
                "DELETE FROM message_definitions WHERE topic_type = ?", [(t,) for t in missing]
            )
    return path


# --- a synthetic mission -------------------------------------------------------------------

IMU_RATE_HZ = 100
DVL_RATE_HZ = 10
DEPTH_RATE_HZ = 10
THRUSTER_RATE_HZ = 20
#: Transport delay: log time = stamp + this, ns.
LATENCY_NS = 3_000_000
THRUSTER_OFFSET_S = -0.010

TOPICS: dict[str, dict[str, Any]] = {
    "imu": {"topic": "/imu/data", "type": "sensor_msgs/msg/Imu", "convention": "enu-flu"},
    "magnetometer": {"topic": "/imu/mag", "type": "sensor_msgs/msg/MagneticField"},
    "dvl": {"topic": "/dvl/twist", "type": "geometry_msgs/msg/TwistWithCovarianceStamped"},
    "depth": {"topic": "/pressure", "type": "sensor_msgs/msg/FluidPressure", "unit": "Pa"},
    "thrusters": {
        "topic": "/thrusters/input",
        "type": "std_msgs/msg/Float64MultiArray",
        "stamp": "log",
        "time_offset_s": THRUSTER_OFFSET_S,
    },
}


def config_with(topics: dict[str, dict[str, Any]] | None = None) -> Config:
    """The Falcon configuration with a ``[topics]`` section (default: :data:`TOPICS`)."""
    return dataclasses.replace(
        falcon_config(), topics=parse_topics(topics if topics is not None else TOPICS, "test")
    )


def _ticks(rate_hz: int, duration_s: float, phase_ns: int = 0) -> np.ndarray:
    n = round(duration_s * rate_hz)
    return EPOCH_NS + phase_ns + np.arange(n, dtype=np.int64) * (NS // rate_hz)


def nav_mission(
    maker: MessageMaker, *, duration_s: float = 3.0, seed: int = 0
) -> tuple[list[Message], SensorData]:
    """Messages of a short mission (all five roles) and the :class:`SensorData` they encode."""
    rng = np.random.default_rng(seed)
    config = falcon_config()
    depth_spec = config.sensors.depth
    assert depth_spec is not None
    flu = np.diag(R_FLU_FRD)
    messages: list[Message] = []

    t_imu = _ticks(IMU_RATE_HZ, duration_s, 1_000_000)
    n = len(t_imu)
    omega = 0.05 * rng.standard_normal((n, 3))
    f = np.column_stack(
        [
            0.2 * rng.standard_normal(n),
            0.1 * rng.standard_normal(n),
            -9.81 + 0.05 * rng.standard_normal(n),
        ]
    )
    m = np.array([15.6e-6, 1.1e-6, 48.0e-6]) + 1e-7 * rng.standard_normal((n, 3))
    for k, t in enumerate(t_imu.tolist()):
        messages.append(
            Message(
                "/imu/data",
                "sensor_msgs/msg/Imu",
                t + LATENCY_NS,
                maker.imu(t, omega[k] * flu, f[k] * flu),
            )
        )
        messages.append(
            Message(
                "/imu/mag",
                "sensor_msgs/msg/MagneticField",
                t + LATENCY_NS,
                maker.mag(t, m[k] * flu),
            )
        )

    t_dvl = _ticks(DVL_RATE_HZ, duration_s, 7_000_000)
    v = np.column_stack(
        [
            0.5 + 0.01 * rng.standard_normal(len(t_dvl)),
            0.02 * rng.standard_normal(len(t_dvl)),
            0.01 * rng.standard_normal(len(t_dvl)),
        ]
    )
    cov_frd = np.diag([1e-4, 2e-4, 3e-4])
    cov_flu = R_FLU_FRD @ cov_frd @ R_FLU_FRD.T
    for k, t in enumerate(t_dvl.tolist()):
        messages.append(
            Message(
                "/dvl/twist",
                "geometry_msgs/msg/TwistWithCovarianceStamped",
                t + 2 * LATENCY_NS,
                maker.twist_cov(t, v[k] * flu, cov_flu),
            )
        )

    t_depth = _ticks(DEPTH_RATE_HZ, duration_s, 3_000_000)
    depth = 5.0 + 0.1 * np.sin(np.arange(len(t_depth)) / 5.0)
    rho_g = depth_spec.water_density * config.vehicle.gravity
    pressure = depth_spec.atmospheric_pressure + rho_g * depth
    for k, t in enumerate(t_depth.tolist()):
        messages.append(
            Message(
                "/pressure",
                "sensor_msgs/msg/FluidPressure",
                t + LATENCY_NS,
                maker.pressure(t, pressure[k]),
            )
        )

    log_thr = _ticks(THRUSTER_RATE_HZ, duration_s, 5_000_000)
    u = np.clip(30.0 * rng.standard_normal((len(log_thr), len(config.vehicle.thrusters))), -90, 90)
    for k, t in enumerate(log_thr.tolist()):
        messages.append(
            Message("/thrusters/input", "std_msgs/msg/Float64MultiArray", t, maker.multiarray(u[k]))
        )

    cov = np.broadcast_to(cov_frd, (len(t_dvl), 3, 3)).copy()
    expected = SensorData(
        imu=ImuSamples(t_ns=t_imu, f_imu=f, omega_imu=omega),
        mag=MagSamples(t_ns=t_imu.copy(), m_mag=m),
        dvl=DvlSamples(
            t_ns=t_dvl,
            v_dvl=v,
            cov_dvl=cov,
            valid=np.ones(len(t_dvl), dtype=bool),
            altitude=np.full(len(t_dvl), np.nan),
            beam_ranges=np.empty((len(t_dvl), 0)),
        ),
        depth=DepthSamples(t_ns=t_depth, depth=depth),
        thrusters=ThrusterInputs(t_ns=log_thr + round(THRUSTER_OFFSET_S * NS), u=u),
        source="expected",
    )
    return messages, expected


def assert_same_data(actual: SensorData, expected: SensorData, *, atol: float = 1e-9) -> None:
    """Every stream of ``actual`` equals ``expected``: stamps exactly, values within ``atol``."""
    for name in ("imu", "mag", "dvl", "depth", "thrusters"):
        a, e = getattr(actual, name), getattr(expected, name)
        assert (a is None) == (e is None), name
        if a is None:
            continue
        for field in dataclasses.fields(e):
            av, ev = getattr(a, field.name), getattr(e, field.name)
            if ev is None or av is None:
                assert av is ev, f"{name}.{field.name}"
                continue
            assert av.shape == ev.shape, f"{name}.{field.name}: {av.shape} != {ev.shape}"
            if field.name == "t_ns" or av.dtype == bool:
                np.testing.assert_array_equal(av, ev, err_msg=f"{name}.{field.name}")
            else:
                np.testing.assert_allclose(
                    av, ev, atol=atol, rtol=0, err_msg=f"{name}.{field.name}"
                )


def restamped(
    maker: MessageMaker, message: Message, t_ns: int, *, log_ns: int | None = None
) -> Message:
    """A copy of ``message`` with header stamp ``t_ns`` (and log time ``log_ns`` if given)."""
    msg = copy.deepcopy(message.msg)
    msg.header.stamp = maker.new("builtin_interfaces/msg/Time", sec=t_ns // NS, nanosec=t_ns % NS)
    return Message(
        message.topic, message.msgtype, message.log_ns if log_ns is None else log_ns, msg
    )


def stamp_of(message: Message) -> int:
    """The header stamp of ``message``, ns."""
    stamp = message.msg.header.stamp
    return int(stamp.sec) * NS + int(stamp.nanosec)


def depth_message(maker: MessageMaker, t_ns: int, depth: float) -> Any:
    """A stamped depth message (``pressure_sensor_msgs/Depth``: header, float64 depth)."""
    return maker.new(
        "pressure_sensor_msgs/msg/Depth",
        header=maker.header(t_ns, "bar30"),
        depth=depth,
        variance=0.0,
    )
