"""The messages a :class:`~smoother.simulate.recording_options.Recording` adds to the bag.

- dvl_msgs/DVLDR on ``/dvl/position``: the DVL's own dead reckoning
  (:mod:`smoother.simulate.dvl_dr`); its dvl_msgs/DVL reports (Water Linked's ROS 2
  driver, the DVL's own x-forward, y-right, z-down frame, ``covariance`` diag(sigma^2))
  are written with the A50's (:mod:`smoother.simulate.messages`);
- ``/controller/command`` (``torpedo_msgs/msg/ControllerCommand``): the fins
  (``float64[N] fin``, degrees) and the propeller (``int64 thruster``, percent), header
  stamp = command time, logged 10 ms later;
- ``/fins/input`` (std_msgs/Float64MultiArray, header-less): a fin vehicle's fins with
  array commands.

The AHRS orientation rides in the IMU message (:mod:`smoother.simulate.messages`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from smoother.config.model import Config
from smoother.simulate.measurements import SensorChunk
from smoother.simulate.options import DvlMessage
from smoother.simulate.recorded_streams import (
    COMMAND_TOPIC,
    COMMAND_TYPE,
    DVL_DR_TOPIC,
    DVL_DR_TYPE,
    DVL_MSGS_DEFINITIONS,
    DVL_MSGS_TOPIC,
    DVL_MSGS_TYPE,
    FIN_TOPIC,
    FIN_TYPE,
    command_definition,
)
from smoother.simulate.recording_options import CommandMessage, Recording

if TYPE_CHECKING:
    from smoother.simulate.messages import MessageFactory

Out = list[tuple[int, int, bytes]]


def recorded_definitions(
    config: Config, recording: Recording, dvl_message: DvlMessage
) -> dict[str, str]:
    """The message definitions the recording needs beyond the standard ones."""
    definitions: dict[str, str] = {}
    if dvl_message is DvlMessage.DVL_MSGS:
        definitions.update(DVL_MSGS_DEFINITIONS)
    if recording.commands is CommandMessage.CUSTOM:
        definitions.update(command_definition(len(config.vehicle.fins)))
    return definitions


def recorded_topics(
    config: Config, recording: Recording, dvl_message: DvlMessage
) -> dict[str, tuple[str, str]]:
    """The recording's own topics (name -> (topic, type)), replacing standard ones by name."""
    topics: dict[str, tuple[str, str]] = {}
    if dvl_message is DvlMessage.DVL_MSGS:
        topics["dvl"] = (DVL_MSGS_TOPIC, DVL_MSGS_TYPE)
        topics["dead_reckoning"] = (DVL_DR_TOPIC, DVL_DR_TYPE)
    if recording.commands is CommandMessage.CUSTOM:
        topics["thrusters"] = (COMMAND_TOPIC, COMMAND_TYPE)
    elif config.vehicle.fins:
        topics["fins"] = (FIN_TOPIC, FIN_TYPE)
    return topics


class RecordedMessages:
    """Builds the recording's own messages of each chunk (module docstring)."""

    def __init__(
        self,
        factory: MessageFactory,
        config: Config,
        recording: Recording,
        dvl_message: DvlMessage,
    ) -> None:
        self.factory = factory
        self.recording = recording
        self.dvl_message = dvl_message
        self._thrusters = len(config.vehicle.thrusters)
        self._fins = len(config.vehicle.fins)
        types = factory.typestore.types
        self._types = types
        if config.vehicle.fins and recording.commands is CommandMessage.ARRAY:
            size = self._fins
            self._fin_layout = types["std_msgs/msg/MultiArrayLayout"](
                dim=[
                    types["std_msgs/msg/MultiArrayDimension"](label="fins", size=size, stride=size)
                ],
                data_offset=0,
            )

    def serialize(self, chunk: SensorChunk, out: Out) -> None:
        """Append the recording's own messages of ``chunk`` to ``out``."""
        if self.dvl_message is DvlMessage.DVL_MSGS:
            self._dead_reckoning(chunk, out)
        if self.recording.commands is CommandMessage.CUSTOM:
            self._commands(chunk, out)
        elif self._fins:
            self._fin_arrays(chunk, out)

    def _dead_reckoning(self, chunk: SensorChunk, out: Out) -> None:
        f = self.factory
        c = chunk.dvl
        dr = c.dead_reckoning
        if dr is None:
            return
        slot_dr = f.slot["dead_reckoning"]
        position = self._types[DVL_DR_TYPE]
        for t, log, p, std, rpy in zip(
            dr.t_ns.tolist(),
            c.log_ns.tolist(),
            dr.position.tolist(),
            dr.pos_std.tolist(),
            dr.rpy_deg.tolist(),
            strict=True,
        ):
            msg = position(
                header=f.header(slot_dr, t, "dvl_link"),
                time=0.0,
                position=f.vector(p),
                pos_std=std,
                roll=rpy[0],
                pitch=rpy[1],
                yaw=rpy[2],
                type="dead_reckoning",
                status=0,
                format="json_v3",
            )
            out.append((log, slot_dr, f.serialized(msg, DVL_DR_TYPE)))

    def _commands(self, chunk: SensorChunk, out: Out) -> None:
        f = self.factory
        slot = f.slot["thrusters"]
        command = self._types[COMMAND_TYPE]
        c = chunk.commands
        for t, log, u in zip(c.t_ns.tolist(), c.log_ns.tolist(), c.u.tolist(), strict=True):
            msg = command(
                header=f.header(slot, t, "base_link"),
                fin=np.array(u[self._thrusters :], dtype=np.float64),
                thruster=round(u[0]),
            )
            out.append((log, slot, f.serialized(msg, COMMAND_TYPE)))

    def _fin_arrays(self, chunk: SensorChunk, out: Out) -> None:
        f = self.factory
        slot = f.slot["fins"]
        array = self._types[FIN_TYPE]
        c = chunk.commands
        for log, u in zip(c.log_ns.tolist(), c.u, strict=True):
            msg: Any = array(layout=self._fin_layout, data=np.array(u[self._thrusters :]))
            out.append((log, slot, f.serialized(msg, FIN_TYPE)))
