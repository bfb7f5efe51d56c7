"""The parts of a simulated recording that :class:`~smoother.simulate.recording_options.Recording`
adds: their topics in ``config.toml``, the sensors and origin they need, and the streams
ingestion reads from them (so the in-memory ``sensor_data`` equals what the bag gives).

- the AHRS (the IMU message's orientation): ``[sensors.ahrs]`` with the sigmas the
  message states (when the vehicle's configuration has none), ``[topics.imu] north =
  "magnetic"`` and ``[origin] magnetic_declination_deg`` (the field's own declination,
  at Lake Vaettern's position unless the configuration has an origin);
- dvl_msgs: ``/dvl/data`` (dvl_msgs/DVL, ``ned-frd``, the velocity covariance
  diag(sigma^2)) and the DVL's dead reckoning ``/dvl/position`` (dvl_msgs/DVLDR);
- the custom controller message ``/controller/command`` (:data:`COMMAND_TYPE`):
  ``[topics.thrusters] field = "thruster"`` (whole percent: the autopilot commands
  integers, :class:`WholeThrusterInputs`) and ``[topics.fins] fields = ["fin[0]", ...]``
  (degrees); with array commands, a fin vehicle's fins on ``/fins/input``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import (
    AhrsSpec,
    Config,
    Convention,
    GeodeticOrigin,
    MagSpec,
    Sensors,
    TopicSpec,
)
from smoother.config.units import Quantity, unit_factor
from smoother.quaternions import multiply, normalize
from smoother.simulate.ahrs import yaw_quaternions
from smoother.simulate.controller import NavigationState, Reference
from smoother.simulate.measurements import SensorChunk, field_declination_rad
from smoother.simulate.options import DvlMessage
from smoother.simulate.recording_options import CommandMessage, Recording
from smoother.simulate.truth import Controls
from smoother.streams import AttitudeSamples, FinAngles, SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

DVL_MSGS_TOPIC = "/dvl/data"
DVL_DR_TOPIC = "/dvl/position"
COMMAND_TOPIC = "/controller/command"
FIN_TOPIC = "/fins/input"
DVL_MSGS_TYPE = "dvl_msgs/msg/DVL"
DVL_BEAM_TYPE = "dvl_msgs/msg/DVLBeam"
DVL_DR_TYPE = "dvl_msgs/msg/DVLDR"
COMMAND_TYPE = "torpedo_msgs/msg/ControllerCommand"
FIN_TYPE = "std_msgs/msg/Float64MultiArray"
#: Where an AHRS recording's origin is when the configuration gives none (Lake Vaettern).
LAKE_VAETTERN = (58.35, 14.55, 88.5)

#: Water Linked's ROS 2 driver messages (waterlinked/dvl-a50-ros2-driver, dvl_msgs).
DVL_MSGS_DEFINITIONS = {
    DVL_MSGS_TYPE: """std_msgs/Header header
float64 time
geometry_msgs/Vector3 velocity
float64 fom
float64[] covariance
float64 altitude
DVLBeam[] beams
bool velocity_valid
int64 status
string form
""",
    DVL_BEAM_TYPE: """int64 id
float64 velocity
float64 distance
float64 rssi
float64 nsd
bool valid
""",
    DVL_DR_TYPE: """std_msgs/Header header
float64 time
geometry_msgs/Vector3 position
float64 pos_std
float64 roll
float64 pitch
float64 yaw
string type
int64 status
string format
""",
}


def command_definition(fins: int) -> dict[str, str]:
    """The controller message of a torpedo AUV with ``fins`` fins (degrees) and a propeller
    (whole percent)."""
    return {COMMAND_TYPE: f"std_msgs/Header header\nfloat64[{fins}] fin\nint64 thruster\n"}


def extra_topics(
    dvl_message: DvlMessage, recording: Recording, fins: int, thruster_delay_ns: int
) -> dict[str, TopicSpec]:
    """The ``[topics]`` the recording adds or replaces (module docstring)."""
    topics: dict[str, TopicSpec] = {}
    if dvl_message is DvlMessage.DVL_MSGS:
        topics["dvl"] = TopicSpec("dvl", DVL_MSGS_TOPIC, DVL_MSGS_TYPE, Convention.NED_FRD)
    if recording.commands is CommandMessage.CUSTOM:
        topics["thrusters"] = TopicSpec(
            "thrusters", COMMAND_TOPIC, COMMAND_TYPE, options={"field": "thruster"}
        )
        topics["fins"] = TopicSpec(
            "fins",
            COMMAND_TOPIC,
            COMMAND_TYPE,
            options={"fields": [f"fin[{i}]" for i in range(fins)]},
        )
    elif fins:
        topics["fins"] = TopicSpec(
            "fins",
            FIN_TOPIC,
            FIN_TYPE,
            time_offset_ns=-thruster_delay_ns,
            options={"stamp": "log"},
        )
    return topics


def recorded_sensors(
    sensors: Sensors, recording: Recording, mag: MagSpec, origin: GeodeticOrigin | None
) -> tuple[Sensors, GeodeticOrigin | None]:
    """The sensors and origin of ``config.toml`` for the recording (module docstring)."""
    if not recording.has_ahrs:
        return sensors, origin
    errors = recording.ahrs
    if sensors.ahrs is None:
        ahrs = AhrsSpec(
            rate_hz=sensors.imu.rate_hz,
            mounting=sensors.imu.mounting,
            roll_pitch_sigma=math.radians(errors.reported_roll_pitch_sigma_deg),
            heading_sigma=math.radians(errors.reported_heading_sigma_deg),
        )
        sensors = dataclasses.replace(sensors, ahrs=ahrs)
    if errors.north == "magnetic":
        declination = math.degrees(field_declination_rad(mag.field_n))
        if origin is None:
            latitude, longitude, height = LAKE_VAETTERN
            origin = GeodeticOrigin(latitude, longitude, height)
        origin = dataclasses.replace(origin, magnetic_declination_deg=declination)
    return sensors, origin


class WholeThrusterInputs:
    """An autopilot whose thruster inputs are whole numbers (a controller message's int64)."""

    def __init__(self, controller: Controls, thrusters: int) -> None:
        self.controller = controller
        self.thrusters = thrusters

    def command(self, reference: Reference, nav: NavigationState) -> FloatArray:
        """The inner autopilot's command with the thruster inputs rounded."""
        inputs = np.array(self.controller.command(reference, nav), dtype=np.float64)
        inputs[: self.thrusters] = np.round(inputs[: self.thrusters])
        return inputs


def ahrs_stream(q_reported: FloatArray, t_ns: Int64Array, config: Config) -> AttitudeSamples:
    """The AHRS stream ingestion reads from the reports: true north, the stated sigmas."""
    q = q_reported
    origin = config.origin
    if config.topics["imu"].options.get("north") == "magnetic" and origin is not None:
        declination = math.radians(origin.magnetic_declination_deg or 0.0)
        q = multiply(yaw_quaternions(np.array([declination]))[0], q)
    q = normalize(q)
    q = np.where(q[:, :1] < 0.0, -q, q)
    spec = config.sensors.ahrs
    sigma = np.full((t_ns.shape[0], 3), np.nan)
    if spec is not None:
        sigma[:] = [spec.roll_pitch_sigma, spec.roll_pitch_sigma, spec.heading_sigma]
    return AttitudeSamples(t_ns=t_ns, q_ns_wxyz=q, sigma_rad=sigma)


def with_recorded_streams(
    data: SensorData,
    config: Config,
    recording: Recording,
    chunks: Sequence[SensorChunk],
    *,
    commands: tuple[Int64Array, FloatArray],
) -> SensorData:
    """``data`` with the streams the recording changes or adds (module docstring);
    ``commands``: the command stamps (measurement time) and every input column."""
    mag = data.mag if recording.has_magnetometer else None
    ahrs = data.ahrs
    reports = [c.imu.q_ahrs_wxyz for c in chunks]
    if recording.has_ahrs and all(r is not None for r in reports):
        q = np.concatenate([r for r in reports if r is not None])
        ahrs = ahrs_stream(q, data.imu.t_ns, config)
    dvl = data.dvl
    if config.topics["dvl"].msgtype == DVL_MSGS_TYPE and dvl is not None and config.sensors.dvl:
        sigma = config.sensors.dvl.noise_sigma
        cov = np.broadcast_to(np.eye(3) * sigma**2, (len(dvl), 3, 3)).copy()
        dvl = dataclasses.replace(dvl, cov_dvl=cov)
    fins = data.fins
    if config.vehicle.fins:
        t_ns, u = commands
        factors = np.array(
            [unit_factor(Quantity.ANGLE, f.input_unit) or 1.0 for f in config.vehicle.fins]
        )
        fins = FinAngles(t_ns=t_ns, angle=u[:, len(config.vehicle.thrusters) :] * factors)
    return dataclasses.replace(data, mag=mag, ahrs=ahrs, dvl=dvl, fins=fins)
