"""ROS messages of the simulated recording (ROS 1 Noetic or ROS 2 Humble types).

Conventions are those of a real ROV recording (REP-103): sensor vectors in
each sensor's frame with FLU axes (``R_FLU_FRD @ x_frd``), SI units, header
stamps = measurement time, the bag's log time = stamp + transport delay;
:class:`~smoother.simulate.options.Quirks` breaks them on request (units,
stamps, clocks, an orientation in the IMU message).

- ``/imu/data`` (sensor_msgs/Imu): rates and specific force, frame ``imu_link``,
  covariances diag(sigma^2), orientation unknown (``orientation_covariance[0] = -1``).
- ``/imu/mag`` (sensor_msgs/MagneticField): tesla, covariance diag(sigma^2).
- ``/dvl/twist`` (geometry_msgs/TwistWithCovarianceStamped): DVL-frame velocity,
  linear covariance diag(sigma^2), angular diagonal -1 (unknown).
- ``/dvl/data`` (waterlinked_a50_ros_driver/DVL, with ``--dvl-message a50``): as the
  Water Linked A50 driver publishes it, invalid reports flagged.
- ``/pressure`` (sensor_msgs/FluidPressure): absolute pressure, Pa, variance sigma^2.
- ``/thrusters/input`` (std_msgs/Float64MultiArray): inputs in config order, no header.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from smoother import quaternions
from smoother.config.model import Config
from smoother.config.units import Quantity, unit_factor
from smoother.rotations import R_FLU_FRD, R_NED_ENU, R_to_quat_wxyz
from smoother.simulate.measurements import SensorChunk, required_sensors
from smoother.simulate.options import NO_QUIRKS, DvlMessage, Quirks
from smoother.simulate.recorded_messages import (
    RecordedMessages,
    recorded_definitions,
    recorded_topics,
)
from smoother.simulate.recorded_streams import DVL_BEAM_TYPE, DVL_MSGS_TYPE
from smoother.simulate.recording_options import STANDARD_RECORDING, Recording

FloatArray = NDArray[np.float64]

IMU_TOPIC = "/imu/data"
MAG_TOPIC = "/imu/mag"
DVL_TWIST_TOPIC = "/dvl/twist"
DVL_A50_TOPIC = "/dvl/data"
PRESSURE_TOPIC = "/pressure"
THRUSTER_TOPIC = "/thrusters/input"

IMU_TYPE = "sensor_msgs/msg/Imu"
MAG_TYPE = "sensor_msgs/msg/MagneticField"
TWIST_TYPE = "geometry_msgs/msg/TwistWithCovarianceStamped"
A50_TYPE = "waterlinked_a50_ros_driver/msg/DVL"
A50_BEAM_TYPE = "waterlinked_a50_ros_driver/msg/DVLBeam"
PRESSURE_TYPE = "sensor_msgs/msg/FluidPressure"
THRUSTER_TYPE = "std_msgs/msg/Float64MultiArray"

#: Field lists of the Water Linked A50 ROS driver (waterlinked/dvl-a50-ros-driver).
A50_MSG_DEFINITIONS = {
    A50_TYPE: """std_msgs/Header header
float64 time
geometry_msgs/Vector3 velocity
float64 fom
float64 altitude
DVLBeam[] beams
bool velocity_valid
int64 status
string form
""",
    A50_BEAM_TYPE: """int64 id
float64 velocity
float64 distance
float64 rssi
float64 nsd
bool valid
""",
}

#: Variance of a published orientation (``Quirks.imu_orientation``), rad^2.
ORIENTATION_VARIANCE = 1e-6

_FLU = np.diag(R_FLU_FRD)  # [1, -1, -1]: FRD components to FLU components


def make_typestore(ros1: bool, extra: dict[str, str] | None = None) -> Typestore:
    """ROS 1 Noetic or ROS 2 Humble types plus the A50 driver's DVL messages and the
    ``extra`` definitions (type name -> .msg text)."""
    typestore = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in {**A50_MSG_DEFINITIONS, **(extra or {})}.items():
        types.update(get_types_from_msg(text, name))
    typestore.register(types)
    return typestore


@dataclass(frozen=True)
class Topic:
    """One connection of the bag."""

    topic: str
    msgtype: str


class MessageFactory:
    """Builds and serialises the messages of sensor chunks, in ROS 1 or ROS 2 form.

    ``serialize`` returns ``(log_ns, topic index, bytes)`` for every message of a
    chunk; the topic index refers to :attr:`topics`.
    """

    def __init__(
        self,
        config: Config,
        dvl_message: DvlMessage,
        *,
        ros1: bool,
        quirks: Quirks = NO_QUIRKS,
        recording: Recording = STANDARD_RECORDING,
    ) -> None:
        self.ros1 = ros1
        self.recording = recording
        self.typestore = make_typestore(ros1, recorded_definitions(config, recording, dvl_message))
        types = self.typestore.types
        self._Header = types["std_msgs/msg/Header"]
        self._Time = types["builtin_interfaces/msg/Time"]
        self._Vector3 = types["geometry_msgs/msg/Vector3"]
        self._Quaternion = types["geometry_msgs/msg/Quaternion"]
        self._Twist = types["geometry_msgs/msg/Twist"]
        self._TwistCov = types["geometry_msgs/msg/TwistWithCovariance"]
        self._types = types
        self.dvl_message = dvl_message
        dvl_topic = (
            Topic(DVL_TWIST_TOPIC, TWIST_TYPE)
            if dvl_message is DvlMessage.TWIST
            else Topic(DVL_A50_TOPIC, A50_TYPE)
        )
        slots = {
            "imu": Topic(IMU_TOPIC, IMU_TYPE),
            "magnetometer": Topic(MAG_TOPIC, MAG_TYPE),
            "dvl": dvl_topic,
            "depth": Topic(PRESSURE_TOPIC, PRESSURE_TYPE),
            "thrusters": Topic(THRUSTER_TOPIC, THRUSTER_TYPE),
        }
        if not recording.has_magnetometer:
            del slots["magnetometer"]
        slots.update(
            {
                name: Topic(*topic)
                for name, topic in recorded_topics(config, recording, dvl_message).items()
            }
        )
        #: The topic index of each stream of the recording (its place in :attr:`topics`).
        self.slot = {name: i for i, name in enumerate(slots)}
        self.topics = tuple(slots.values())
        s = config.sensors
        mag, dvl, depth = required_sensors(config)
        self.quirks = quirks
        # published value = SI value / factor of the published unit
        self._gyro_per_si = 1.0 / (unit_factor(Quantity.ANGULAR_RATE, quirks.gyro_unit) or 1.0)
        self._accel_per_si = 1.0 / (unit_factor(Quantity.ACCELERATION, quirks.accel_unit) or 1.0)
        self._pressure_per_si = 1.0 / (unit_factor(Quantity.PRESSURE, quirks.pressure_unit) or 1.0)
        self._offset_ns = {
            self.slot[role]: quirks.clock_offset_ns(role)
            for role in ("imu", "magnetometer", "dvl", "depth")
            if role in self.slot
        }
        self._imu_orientation_cov = np.zeros(9)
        if recording.has_ahrs and config.sensors.ahrs is not None:
            spec = config.sensors.ahrs
            self._imu_orientation_cov[[0, 4, 8]] = np.square(
                [spec.roll_pitch_sigma, spec.roll_pitch_sigma, spec.heading_sigma]
            )
        elif quirks.imu_orientation:
            self._imu_orientation_cov[[0, 4, 8]] = ORIENTATION_VARIANCE
        else:
            self._imu_orientation_cov[0] = -1.0
        self.extras = RecordedMessages(self, config, recording, dvl_message)
        self._gyro_cov = np.diag(np.full(3, (s.imu.gyro_sigma * self._gyro_per_si) ** 2)).ravel()
        self._accel_cov = np.diag(np.full(3, (s.imu.accel_sigma * self._accel_per_si) ** 2)).ravel()
        self._mag_cov = np.diag(np.full(3, mag.noise_sigma**2)).ravel()
        twist_cov = np.zeros((6, 6))
        twist_cov[:3, :3] = np.eye(3) * dvl.noise_sigma**2
        twist_cov[3:, 3:] = -np.eye(3)
        self._twist_cov = twist_cov.ravel()
        self._dvl_msgs_covariance = (np.eye(3) * dvl.noise_sigma**2).ravel()
        self._pressure_variance = (depth.noise_sigma * self._pressure_per_si) ** 2
        n = self._thruster_count = len(config.vehicle.thrusters)
        self._layout = types["std_msgs/msg/MultiArrayLayout"](
            dim=[types["std_msgs/msg/MultiArrayDimension"](label="thrusters", size=n, stride=n)],
            data_offset=0,
        )
        self._seq = [0] * len(self.topics)
        self._serialize: Callable[[object, str], memoryview] = (
            self.typestore.serialize_ros1 if ros1 else self.typestore.serialize_cdr
        )

    def header(self, index: int, t_ns: int, frame_id: str) -> Any:
        """The header of a message of topic ``index`` at ``t_ns`` (the quirks applied)."""
        t_ns += self._offset_ns.get(index, 0)
        if index == self.slot["imu"] and self.quirks.zero_imu_stamps:
            t_ns = 0
        stamp = self._Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        if self.ros1:
            self._seq[index] += 1
            return self._Header(seq=self._seq[index], stamp=stamp, frame_id=frame_id)
        return self._Header(stamp=stamp, frame_id=frame_id)

    def vector(self, v: list[float]) -> Any:
        """A geometry_msgs/Vector3."""
        return self._Vector3(x=v[0], y=v[1], z=v[2])

    def serialized(self, msg: object, msgtype: str) -> bytes:
        """The bytes of ``msg`` in the bag's format."""
        return bytes(self._serialize(msg, msgtype))

    def serialize(self, chunk: SensorChunk) -> list[tuple[int, int, bytes]]:
        """All messages of ``chunk`` as (log time ns, topic index, serialised bytes)."""
        out: list[tuple[int, int, bytes]] = []
        self._imu_messages(chunk, out)
        self._dvl_messages(chunk, out)
        self._pressure_messages(chunk, out)
        if (
            "thrusters" in self.slot
            and self.topics[self.slot["thrusters"]].msgtype == THRUSTER_TYPE
        ):
            self._thruster_messages(chunk, out)
        self.extras.serialize(chunk, out)
        return out

    def _imu_messages(self, chunk: SensorChunk, out: list[tuple[int, int, bytes]]) -> None:
        imu, mag = self._types[IMU_TYPE], self._types[MAG_TYPE]
        c = chunk.imu
        quaternion = self._Quaternion
        rows = zip(
            c.t_ns.tolist(),
            c.log_ns.tolist(),
            (c.omega_imu * (_FLU * self._gyro_per_si)).tolist(),
            (c.f_imu * (_FLU * self._accel_per_si)).tolist(),
            self._orientations_xyzw(
                c.q_nimu_wxyz if c.q_ahrs_wxyz is None else c.q_ahrs_wxyz
            ).tolist(),
            strict=True,
        )
        for t, log, omega, f, q in rows:
            msg = imu(
                header=self.header(self.slot["imu"], t, "imu_link"),
                orientation=quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
                orientation_covariance=self._imu_orientation_cov,
                angular_velocity=self.vector(omega),
                angular_velocity_covariance=self._gyro_cov,
                linear_acceleration=self.vector(f),
                linear_acceleration_covariance=self._accel_cov,
            )
            out.append((log, self.slot["imu"], bytes(self._serialize(msg, IMU_TYPE))))
        if "magnetometer" not in self.slot:
            return
        m = chunk.mag
        for t, log, field in zip(
            m.t_ns.tolist(), m.log_ns.tolist(), (m.m_mag * _FLU).tolist(), strict=True
        ):
            field_msg = mag(
                header=self.header(self.slot["magnetometer"], t, "imu_link"),
                magnetic_field=self.vector(field),
                magnetic_field_covariance=self._mag_cov,
            )
            out.append(
                (log, self.slot["magnetometer"], bytes(self._serialize(field_msg, MAG_TYPE)))
            )

    def _orientations_xyzw(self, q_nimu_wxyz: FloatArray) -> FloatArray:
        """ROS orientations ``q_xyzw`` of the IMU frame (FLU) in ENU, or identity rows."""
        n = q_nimu_wxyz.shape[0]
        if not self.quirks.imu_orientation and not self.recording.has_ahrs:
            return np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
        R_n_imu = quaternions.to_rotation_matrices(q_nimu_wxyz)
        R_enu_flu = R_NED_ENU.T @ R_n_imu @ R_FLU_FRD
        q_wxyz = np.array([R_to_quat_wxyz(R) for R in R_enu_flu]).reshape(n, 4)
        return np.asarray(q_wxyz[:, [1, 2, 3, 0]], dtype=np.float64)

    def _dvl_messages(self, chunk: SensorChunk, out: list[tuple[int, int, bytes]]) -> None:
        c = chunk.dvl
        # Water Linked's ROS 2 driver reports in the DVL's own FRD axes, the others FLU
        frd = self.dvl_message is DvlMessage.DVL_MSGS
        velocities = (c.v_dvl if frd else c.v_dvl * _FLU).tolist()
        if self.dvl_message is DvlMessage.TWIST:
            twist = self._types[TWIST_TYPE]
            zero = self.vector([0.0, 0.0, 0.0])
            for t, log, v in zip(c.t_ns.tolist(), c.log_ns.tolist(), velocities, strict=True):
                msg = twist(
                    header=self.header(self.slot["dvl"], t, "dvl_link"),
                    twist=self._TwistCov(
                        twist=self._Twist(linear=self.vector(v), angular=zero),
                        covariance=self._twist_cov,
                    ),
                )
                out.append((log, self.slot["dvl"], bytes(self._serialize(msg, TWIST_TYPE))))
            return
        report_type, beam_type = (
            (DVL_MSGS_TYPE, DVL_BEAM_TYPE) if frd else (A50_TYPE, A50_BEAM_TYPE)
        )
        report, beam = self._types[report_type], self._types[beam_type]
        covariance = {"covariance": self._dvl_msgs_covariance} if frd else {}
        rows = zip(
            c.t_ns.tolist(),
            c.log_ns.tolist(),
            velocities,
            c.valid.tolist(),
            c.altitude.tolist(),
            c.beam_ranges.tolist(),
            c.beam_velocities.tolist(),
            c.fom.tolist(),
            c.since_last_ms.tolist(),
            strict=True,
        )
        for t, log, v, valid, altitude, ranges, beam_v, fom, since in rows:
            beams = [
                beam(
                    id=i,
                    velocity=0.0 if math.isnan(r) else bv,
                    distance=-1.0 if math.isnan(r) else r,
                    rssi=-40.0,
                    nsd=-90.0,
                    valid=not math.isnan(r),
                )
                for i, (r, bv) in enumerate(zip(ranges, beam_v, strict=True))
            ]
            msg = report(
                header=self.header(self.slot["dvl"], t, "dvl_link"),
                time=since,
                velocity=self.vector(v),
                fom=fom,
                altitude=altitude if valid else -1.0,
                beams=beams,
                velocity_valid=valid,
                status=0,
                form="json_v3",
                **covariance,
            )
            out.append((log, self.slot["dvl"], bytes(self._serialize(msg, report_type))))

    def _pressure_messages(self, chunk: SensorChunk, out: list[tuple[int, int, bytes]]) -> None:
        fluid = self._types[PRESSURE_TYPE]
        c = chunk.depth
        for t, log, p in zip(c.t_ns.tolist(), c.log_ns.tolist(), c.pressure.tolist(), strict=True):
            msg = fluid(
                header=self.header(self.slot["depth"], t, "pressure_link"),
                fluid_pressure=p * self._pressure_per_si,
                variance=self._pressure_variance,
            )
            out.append((log, self.slot["depth"], bytes(self._serialize(msg, PRESSURE_TYPE))))

    def _thruster_messages(self, chunk: SensorChunk, out: list[tuple[int, int, bytes]]) -> None:
        array = self._types[THRUSTER_TYPE]
        c = chunk.commands
        n = self._thruster_count
        for log, u in zip(c.log_ns.tolist(), c.u, strict=True):
            msg = array(layout=self._layout, data=np.array(u[:n], dtype=np.float64))
            out.append((log, self.slot["thrusters"], bytes(self._serialize(msg, THRUSTER_TYPE))))
