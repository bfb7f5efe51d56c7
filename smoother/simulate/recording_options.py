"""What a simulated recording carries besides the standard topics (no heavy imports here).

:class:`Recording` chooses, per scenario (``Scenario.recording``) or per run:

- ``heading`` (:class:`HeadingTopics`): a magnetometer topic (``/imu/mag``, the
  default), the IMU message's own AHRS orientation instead (no magnetometer topic, as
  an IMU that computes its attitude from its own magnetometer publishes it), or both;
- ``dvl``: the DVL message (:class:`~smoother.simulate.options.DvlMessage`; ``None``
  keeps the run's ``dvl_message``); ``dvl-msgs`` also writes the DVL's own dead
  reckoning (dvl_msgs/DVLDR on ``/dvl/position``);
- ``commands`` (:class:`CommandMessage`): the thruster inputs as a Float64MultiArray
  (and a fin vehicle's fins as another on ``/fins/input``), or one custom controller
  message ``header; float64[N] fin (deg); int64 thruster (percent)`` on
  ``/controller/command``, a type only the bag's own definitions describe;
- ``ahrs`` (:class:`AhrsErrors`): the simulated AHRS's errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from smoother.simulate.options import DvlMessage


class HeadingTopics(Enum):
    """Which heading the recording carries."""

    MAGNETOMETER = "magnetometer"  # /imu/mag; the IMU message has no orientation
    AHRS = "ahrs"  # the IMU message's orientation; no magnetometer topic
    BOTH = "both"  # /imu/mag and the IMU message's orientation


class CommandMessage(Enum):
    """How the recording carries the actuator inputs."""

    ARRAY = "array"  # std_msgs/Float64MultiArray per actuator kind
    CUSTOM = "custom"  # one controller message with fin[] and thruster


@dataclass(frozen=True)
class AhrsErrors:
    """The simulated AHRS's errors (its own attitude filter's output, on the IMU instants).

    White noise per report (``roll_pitch_sigma_deg``, ``heading_sigma_deg``), a slow
    first-order Gauss-Markov heading error (``heading_wander_deg`` RMS, correlation time
    ``heading_wander_s``: the filter following disturbances of its magnetometer), a
    constant ``heading_bias_deg`` (the AHRS's heading minus the truth), and its north:
    ``"magnetic"`` (the AHRS levels its magnetometer against the field: true north plus
    the field's declination) or ``"true"``. ``reported_*`` are the sigmas the message's
    ``orientation_covariance`` states.
    """

    roll_pitch_sigma_deg: float = 0.05
    heading_sigma_deg: float = 0.2
    heading_wander_deg: float = 0.05
    heading_wander_s: float = 30.0
    heading_bias_deg: float = 0.0
    north: str = "magnetic"
    reported_roll_pitch_sigma_deg: float = 0.3
    reported_heading_sigma_deg: float = 0.5

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (for scenario.json)."""
        return {
            "roll_pitch_sigma_deg": self.roll_pitch_sigma_deg,
            "heading_sigma_deg": self.heading_sigma_deg,
            "heading_wander_deg": self.heading_wander_deg,
            "heading_wander_s": self.heading_wander_s,
            "heading_bias_deg": self.heading_bias_deg,
            "north": self.north,
            "reported_roll_pitch_sigma_deg": self.reported_roll_pitch_sigma_deg,
            "reported_heading_sigma_deg": self.reported_heading_sigma_deg,
        }


@dataclass(frozen=True)
class Recording:
    """The topics of a recording beyond the standard set (module docstring)."""

    heading: HeadingTopics = HeadingTopics.MAGNETOMETER
    dvl: DvlMessage | None = None
    commands: CommandMessage = CommandMessage.ARRAY
    ahrs: AhrsErrors = field(default_factory=AhrsErrors)

    @property
    def has_magnetometer(self) -> bool:
        """Whether ``/imu/mag`` is written."""
        return self.heading is not HeadingTopics.AHRS

    @property
    def has_ahrs(self) -> bool:
        """Whether the IMU message carries the AHRS orientation."""
        return self.heading is not HeadingTopics.MAGNETOMETER

    def to_json(self) -> dict[str, object]:
        """A JSON-ready dict (for scenario.json)."""
        return {
            "heading": self.heading.value,
            "dvl": None if self.dvl is None else self.dvl.value,
            "commands": self.commands.value,
            "ahrs": self.ahrs.to_json() if self.has_ahrs else None,
        }


#: The standard recording of the ROV scenarios.
STANDARD_RECORDING = Recording()
