"""Mission scenarios: leg plans, water current, seabed, DVL outages and truth mismatch.

A scenario describes what the operator asks of the vehicle (a plan of legs
with reference speed, heading and depth), the environment (water current
``c_n``, NED, m/s; a seabed for the DVL's beams, :mod:`smoother.simulate.seabed`)
and how the truth vehicle differs from the navigation model. Positions are local NED metres from the
start point; headings are degrees clockwise from north.

``--duration`` stretches a scenario: :meth:`Scenario.plan` repeats the
scenario's legs (the lake transect runs back and forth, the survey mows the
next block) until the plan covers the requested time, and periodic DVL
outage segments repeat with the scenario's base duration.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from smoother.config.model import Vehicle
from smoother.errors import ScenarioError
from smoother.simulate.options import DvlMessage
from smoother.simulate.recording_options import (
    AhrsErrors,
    CommandMessage,
    HeadingTopics,
    Recording,
)
from smoother.simulate.seabed import RandomMounds, SandWaves, Seabed
from smoother.simulate.sensor_errors import HeadingDrift
from smoother.vehicle import Mismatch

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Hold:
    """Stop for ``duration_s``: zero surge and sway speed, heading kept, at ``depth`` (m)."""

    duration_s: float
    depth: float


@dataclass(frozen=True)
class Cruise:
    """Timed leg at ``speed`` (m/s, negative = backwards) on ``heading_deg``.

    ``heading_deg = None`` keeps the heading the vehicle has when the leg starts.
    """

    duration_s: float
    speed: float
    depth: float
    heading_deg: float | None = None


@dataclass(frozen=True)
class Goto:
    """Follow the straight line from the previous waypoint to ``(north, east)`` (m, NED).

    Line-of-sight guidance at ``speed`` (m/s); the leg ends when the along-track
    distance left is below the guidance's arrival radius.
    """

    north: float
    east: float
    speed: float
    depth: float


@dataclass(frozen=True)
class Thrust:
    """Pilot's thrust for ``duration_s``: surge and sway force as fractions of the most the
    thrusters give in that axis (``-1..1``, negative = backwards / to port), heading and depth
    held by the autopilot (``heading_deg = None`` keeps the heading the leg starts with).

    What a pilot drives to identify the vehicle: steps of force, not of speed, so the
    response shows the inertia as well as the drag.
    """

    duration_s: float
    surge: float
    sway: float
    depth: float
    heading_deg: float | None = None

    def __post_init__(self) -> None:
        if not (abs(self.surge) <= 1.0 and abs(self.sway) <= 1.0):
            raise ScenarioError(
                f"thrust leg: surge {self.surge} and sway {self.sway} are fractions in [-1, 1]"
            )


Leg = Hold | Cruise | Goto | Thrust


@dataclass(frozen=True)
class Current:
    """Water current over ground, NED (m/s): constant plus a slowly rotating part.

    ``c_n(t) = s [cos(chi), sin(chi), 0] + a [cos(w t + phi), sin(w t + phi), 0]``
    with ``chi`` the direction the water flows towards (clockwise from north),
    ``w = 2 pi / period_s``; its rate is ``c_dot_n = a w [-sin(w t + phi), cos(w t + phi), 0]``.
    """

    speed: float = 0.0
    towards_deg: float = 0.0
    variation: float = 0.0
    period_s: float = 600.0
    phase_deg: float = 0.0

    def c_n(self, t_s: ArrayLike) -> FloatArray:
        """Current (N, 3), m/s, at times ``t_s`` (s from mission start)."""
        t = np.asarray(t_s, dtype=float)
        chi = math.radians(self.towards_deg)
        angle = 2.0 * math.pi * t / self.period_s + math.radians(self.phase_deg)
        out = np.zeros((t.shape[0], 3))
        out[:, 0] = self.speed * math.cos(chi) + self.variation * np.cos(angle)
        out[:, 1] = self.speed * math.sin(chi) + self.variation * np.sin(angle)
        return out

    def c_dot_n(self, t_s: ArrayLike) -> FloatArray:
        """Rate of the current (N, 3), m/s^2, at times ``t_s``."""
        t = np.asarray(t_s, dtype=float)
        rate = 2.0 * math.pi / self.period_s
        angle = rate * t + math.radians(self.phase_deg)
        out = np.zeros((t.shape[0], 3))
        out[:, 0] = -self.variation * rate * np.sin(angle)
        out[:, 1] = self.variation * rate * np.cos(angle)
        return out

    def to_json(self) -> dict[str, float]:
        """The parameters, for scenario.json."""
        return {
            "speed_m_s": self.speed,
            "towards_deg": self.towards_deg,
            "variation_m_s": self.variation,
            "period_s": self.period_s,
            "phase_deg": self.phase_deg,
        }


@dataclass(frozen=True)
class MismatchLevels:
    """How far the truth vehicle departs from the navigation model, relative to the vehicle.

    - ``added_mass_coupling``: off-diagonal added mass between sway and yaw and
      between surge and pitch, as a fraction of ``sqrt(M_A_ii M_A_jj)``.
    - ``damping_coupling``: linear damping coupling sway-yaw and surge-pitch, as
      a fraction of ``sqrt(d_ii d_jj)`` (below 1 keeps the damping dissipative).
    - ``quadratic_speed_gain`` (s/m), ``thrust_loss_per_speed`` (s/m),
      ``thruster_time_constant`` (s): as in :class:`smoother.vehicle.Mismatch`.
    """

    added_mass_coupling: float = 0.0
    damping_coupling: float = 0.0
    quadratic_speed_gain: float = 0.0
    thrust_loss_per_speed: float = 0.0
    thruster_time_constant: float | None = None

    def for_vehicle(self, vehicle: Vehicle) -> Mismatch:
        """The :class:`Mismatch` these levels give for ``vehicle``."""
        added = np.zeros((6, 6))
        coupling = np.zeros((6, 6))
        M_A = np.asarray(vehicle.added_mass, dtype=float)
        d_l = np.asarray(vehicle.linear_damping, dtype=float)
        for i, j in ((1, 5), (0, 4)):  # sway-yaw, surge-pitch
            added[i, j] = added[j, i] = self.added_mass_coupling * math.sqrt(
                abs(M_A[i, i] * M_A[j, j])
            )
            coupling[i, j] = coupling[j, i] = self.damping_coupling * math.sqrt(d_l[i] * d_l[j])
        return Mismatch(
            added_mass_offdiag=added,
            linear_damping_coupling=coupling,
            quadratic_damping_speed_gain=self.quadratic_speed_gain,
            thrust_loss_per_speed=self.thrust_loss_per_speed,
            thruster_time_constant=self.thruster_time_constant,
        )


#: Falcon-like field mismatch: sway/yaw and surge/pitch coupling, drag growing with speed,
#: thrust loss in the inflow, and the 120 ms thruster rise time (T = 0.12 s / 2.2 = 0.055 s).
FIELD_MISMATCH = MismatchLevels(
    added_mass_coupling=0.15,
    damping_coupling=0.3,
    quadratic_speed_gain=0.25,
    thrust_loss_per_speed=0.15,
    thruster_time_constant=0.055,
)


@dataclass(frozen=True)
class Scenario:
    """One named mission: plan, environment, DVL outages and mismatch.

    ``legs(cycle)`` gives the legs of the ``cycle``-th repetition (0 first);
    ``base_duration_s`` is the default duration and the period of the
    scenario's DVL outage segments ``dvl_outages_s`` (start, end) in seconds.
    ``hard_iron`` (T, magnetometer frame) and ``soft_iron`` are the truth
    magnetometer's uncalibrated iron effects, ``mag_heading_drift`` its slowly varying
    heading error (none unless given). ``vehicle``: the packaged vehicle flown when
    no configuration is given; ``recording``: what the recording carries by default
    (:class:`~smoother.simulate.recording_options.Recording`).
    """

    name: str
    description: str
    base_duration_s: float
    start_depth: float
    start_heading_deg: float
    legs: Callable[[int], Sequence[Leg]]
    current: Current
    seabed: Seabed
    mismatch: MismatchLevels
    dvl_outages_s: tuple[tuple[float, float], ...] = ()
    hard_iron: FloatArray = field(default_factory=lambda: np.zeros(3))
    soft_iron: FloatArray = field(default_factory=lambda: np.eye(3))
    vehicle: str = "falcon"
    recording: Recording = field(default_factory=Recording)
    mag_heading_drift: HeadingDrift | None = None

    def plan(self, duration_s: float) -> tuple[Leg, ...]:
        """Legs covering at least ``duration_s`` (repeating the scenario's cycle)."""
        legs: list[Leg] = []
        cycle = 0
        while True:
            legs.extend(self.legs(cycle))
            cycle += 1
            if cycle * self.base_duration_s >= duration_s:
                return tuple(legs)

    def outages(self, duration_s: float) -> tuple[tuple[float, float], ...]:
        """The scenario's DVL outage segments repeated every ``base_duration_s`` up to the end."""
        segments: list[tuple[float, float]] = []
        offset = 0.0
        while offset < duration_s:
            for start, end in self.dvl_outages_s:
                if offset + start < duration_s:
                    segments.append((offset + start, min(offset + end, duration_s)))
            offset += self.base_duration_s
        return tuple(segments)


def _lake_transect_legs(cycle: int) -> Sequence[Leg]:
    """The paper's field test (Fig. 6): about 45 m north and 40 m west along a cable.

    Odd cycles run the transect back to the start.
    """
    depth = 3.0
    waypoints = [(0.0, 0.0), (14.0, -2.0), (28.0, -10.0), (38.0, -25.0), (45.5, -40.5)]
    if cycle % 2 == 1:
        waypoints.reverse()
    legs: list[Leg] = [Hold(duration_s=8.0, depth=depth)]
    legs.extend(Goto(north=n, east=e, speed=0.37, depth=depth) for n, e in waypoints[1:])
    legs.extend(
        [
            Cruise(duration_s=6.0, speed=0.05, depth=depth),
            Cruise(duration_s=12.0, speed=-0.08, depth=depth),  # the slow backwards creep
            Hold(duration_s=10.0, depth=depth),
        ]
    )
    return legs


_SURVEY_LINES = 8
_SURVEY_LINE_LENGTH = 150.0
_SURVEY_SPACING = 15.0


def _survey_legs(cycle: int) -> Sequence[Leg]:
    """A lawnmower block of north-south lines; odd cycles mow it back, offset by half a line."""
    depth = 12.0
    speed = 0.6
    east_offset = 0.0 if cycle % 2 == 0 else 0.5 * _SURVEY_SPACING
    lines = list(range(_SURVEY_LINES))
    if cycle % 2 == 1:
        lines.reverse()
    legs: list[Leg] = []
    if cycle == 0:
        legs.append(Hold(duration_s=10.0, depth=depth))
    for j in lines:
        east = east_offset + j * _SURVEY_SPACING
        northward = j % 2 == 0
        start_n, end_n = (0.0, _SURVEY_LINE_LENGTH) if northward else (_SURVEY_LINE_LENGTH, 0.0)
        legs.append(Goto(north=start_n, east=east, speed=speed, depth=depth))
        legs.append(Goto(north=end_n, east=east, speed=speed, depth=depth))
    return legs


_GRID_SIZE = 60.0
_GRID_LINES = (0.0, 20.0, 40.0, 60.0)
_GRID_CROSS_LINES = (10.0, 30.0, 50.0)


def _seabed_survey_legs(cycle: int) -> Sequence[Leg]:
    """North-south lines 20 m apart over a 60 m block, then east-west cross lines: every
    cross line crosses every line; each cycle surveys the block again from its corner."""
    depth = 12.0
    speed = 0.6
    legs: list[Leg] = [Hold(duration_s=10.0, depth=depth)] if cycle == 0 else []
    legs.append(Goto(north=0.0, east=0.0, speed=speed, depth=depth))
    ends = (0.0, _GRID_SIZE)
    for j, east in enumerate(_GRID_LINES):
        start, end = ends if j % 2 == 0 else ends[::-1]
        legs.append(Goto(north=start, east=east, speed=speed, depth=depth))
        legs.append(Goto(north=end, east=east, speed=speed, depth=depth))
    for j, north in enumerate(_GRID_CROSS_LINES):
        start, end = ends[::-1] if j % 2 == 0 else ends
        legs.append(Goto(north=north, east=start, speed=speed, depth=depth))
        legs.append(Goto(north=north, east=end, speed=speed, depth=depth))
    return legs


#: The seabed of ``seabed-survey``: a gentle slope, two sets of sand waves, mounds and
#: boulders scattered over the block and its surroundings (seeded: the same for every run).
SURVEY_TERRAIN = Seabed(
    depth=20.0,
    slope_n=0.005,
    slope_e=-0.003,
    sand_waves=(
        SandWaves(amplitude=0.2, wavelength=14.0, direction_deg=30.0),
        SandWaves(amplitude=0.08, wavelength=6.0, direction_deg=100.0, phase_deg=40.0),
    ),
    random_mounds=(
        RandomMounds(
            count=30,
            north=(-10.0, 70.0),
            east=(-10.0, 70.0),
            height=(0.3, 1.5),
            radius=(1.5, 5.0),
            seed=16,
        ),
        RandomMounds(
            count=10,
            north=(-10.0, 70.0),
            east=(-10.0, 70.0),
            height=(0.4, 1.0),
            radius=(0.4, 0.8),
            seed=17,
        ),
    ),
)


_LOOP_BLOCK = 150.0
_LOOP_SPACING = 20.0


def _loop_survey_legs(cycle: int) -> Sequence[Leg]:
    """A 150 m block twice, each time from its corner: north-south lines 20 m apart, then
    east-west cross lines between them (every cross line crosses every line), about
    76 min per block."""
    depth = 12.0
    legs: list[Leg] = [Hold(duration_s=10.0, depth=depth)] if cycle == 0 else []
    return [*legs, *_loop_block(depth), *_loop_block(depth)]


def _loop_block(depth: float) -> list[Leg]:
    """One block of :func:`_loop_survey_legs` at ``depth`` (m) and 0.6 m/s."""
    speed = 0.6
    legs: list[Leg] = [Goto(north=0.0, east=0.0, speed=speed, depth=depth)]
    ends = (0.0, _LOOP_BLOCK)
    lines = np.arange(0.0, _LOOP_BLOCK + 1.0, _LOOP_SPACING)
    for j, east in enumerate(lines):
        start, end = ends if j % 2 == 0 else ends[::-1]
        legs.append(Goto(north=start, east=float(east), speed=speed, depth=depth))
        legs.append(Goto(north=end, east=float(east), speed=speed, depth=depth))
    for j, north in enumerate(lines[:-1] + 0.5 * _LOOP_SPACING):
        start, end = ends[::-1] if j % 2 == 0 else ends
        legs.append(Goto(north=float(north), east=start, speed=speed, depth=depth))
        legs.append(Goto(north=float(north), east=end, speed=speed, depth=depth))
    return legs


#: The seabed of ``loop-survey``: that of ``seabed-survey`` with its mounds and boulders
#: spread over the larger block.
LOOP_TERRAIN = dataclasses.replace(
    SURVEY_TERRAIN,
    random_mounds=tuple(
        dataclasses.replace(
            mounds, count=mounds.count * 6, north=(-10.0, 170.0), east=(-10.0, 170.0)
        )
        for mounds in SURVEY_TERRAIN.random_mounds
    ),
)


def _mag_calibration_legs(cycle: int) -> Sequence[Leg]:
    """Two slow turns through eight headings (20 s each) at 0.3 m/s: data to fit the iron."""
    depth = 5.0
    legs: list[Leg] = [Hold(duration_s=8.0, depth=depth)] if cycle == 0 else []
    for turn in range(2):
        headings = [45.0 * k for k in range(8)]
        if turn == 1:
            headings.reverse()
        legs.extend(
            Cruise(duration_s=20.0, speed=0.3, depth=depth, heading_deg=h) for h in headings
        )
    return legs


def _identification_legs(cycle: int) -> Sequence[Leg]:
    """A system-identification run: force steps in surge (forward and reversed) and sway,
    turns at speed, heading steps on the spot and depth steps; every cycle the same."""
    depth = 4.0
    legs: list[Leg] = [Hold(duration_s=8.0, depth=depth)] if cycle == 0 else []
    legs += [
        Thrust(duration_s=14.0, surge=f, sway=0.0, depth=depth) for f in (0.08, 0.2, 0.45, 0.8)
    ]
    legs += [
        Thrust(duration_s=10.0, surge=0.0, sway=0.0, depth=depth),
        Thrust(duration_s=14.0, surge=-0.5, sway=0.0, depth=depth),
        Thrust(duration_s=8.0, surge=0.0, sway=0.0, depth=depth),
        Thrust(duration_s=12.0, surge=0.0, sway=0.6, depth=depth),
        Thrust(duration_s=12.0, surge=0.0, sway=-0.6, depth=depth),
        Thrust(duration_s=8.0, surge=0.0, sway=0.0, depth=depth),
        Cruise(duration_s=25.0, speed=0.6, depth=depth, heading_deg=90.0),
        Cruise(duration_s=25.0, speed=0.9, depth=depth + 2.0, heading_deg=270.0),
        Cruise(duration_s=15.0, speed=0.3, depth=depth, heading_deg=180.0),
        Hold(duration_s=6.0, depth=depth),
        Cruise(duration_s=15.0, speed=0.0, depth=depth + 1.5, heading_deg=0.0),
        Thrust(duration_s=10.0, surge=0.3, sway=-0.4, depth=depth),
        Hold(duration_s=8.0, depth=depth),
    ]
    return legs


#: A torpedo AUV's mismatch: less drag growth and thrust loss at its speed than the Falcon's
#: field levels (1.5 m/s would give +37 % drag and -22 % thrust at those), a 0.1 s
#: propeller lag.
TORPEDO_MISMATCH = MismatchLevels(
    added_mass_coupling=0.15,
    damping_coupling=0.3,
    quadratic_speed_gain=0.1,
    thrust_loss_per_speed=0.05,
    thruster_time_constant=0.1,
)


def _torpedo_survey_legs(cycle: int) -> Sequence[Leg]:
    """Four 200 m east-west lines 40 m apart at 1.5 m/s and 10 m depth, turning at the ends."""
    depth, speed, length, spacing = 10.0, 1.5, 200.0, 40.0
    legs: list[Leg] = []
    if cycle == 0:
        legs.append(Cruise(duration_s=20.0, speed=speed, depth=depth, heading_deg=90.0))
    offset = 0.0 if cycle % 2 == 0 else spacing / 2.0
    for j in range(4):
        north = -(offset + j * spacing)
        eastward = j % 2 == 0
        start, end = (30.0, 30.0 + length) if eastward else (30.0 + length, 30.0)
        legs.append(Goto(north=north, east=start, speed=speed, depth=depth))
        legs.append(Goto(north=north, east=end, speed=speed, depth=depth))
    return legs


SCENARIOS: dict[str, Scenario] = {
    "lake-transect": Scenario(
        name="lake-transect",
        description=(
            "the paper's Lake Vaettern field test: about 45 m north and 40 m west in about "
            "220 s at 3 m depth, a slow backwards creep near 200 s, no current"
        ),
        base_duration_s=220.0,
        start_depth=3.0,
        start_heading_deg=0.0,
        legs=_lake_transect_legs,
        current=Current(),
        seabed=Seabed(depth=8.0, slope_n=0.02, undulation=0.3, wavelength=30.0),
        mismatch=FIELD_MISMATCH,
    ),
    "survey": Scenario(
        name="survey",
        description=(
            "a lawnmower survey of 150 m lines 15 m apart at 0.6 m/s and 12 m depth, 30 min, "
            "0.2 m/s current slowly turning, two DVL outages per 30 min"
        ),
        base_duration_s=1800.0,
        start_depth=12.0,
        start_heading_deg=0.0,
        legs=_survey_legs,
        current=Current(speed=0.2, towards_deg=60.0, variation=0.03, period_s=900.0),
        seabed=Seabed(depth=22.0, slope_e=0.01, undulation=0.8, wavelength=80.0),
        mismatch=FIELD_MISMATCH,
        dvl_outages_s=((420.0, 480.0), (1250.0, 1370.0)),
    ),
    "seabed-survey": Scenario(
        name="seabed-survey",
        description=(
            "a 60 m block of north-south lines 20 m apart and east-west cross lines at 0.6 m/s "
            "and 12 m depth, about 8 m above a seabed with sand waves, mounds and boulders: "
            "twelve crossings for the seabed map's crossover check, 0.1 m/s current"
        ),
        base_duration_s=900.0,
        start_depth=12.0,
        start_heading_deg=0.0,
        legs=_seabed_survey_legs,
        current=Current(speed=0.1, towards_deg=60.0),
        seabed=SURVEY_TERRAIN,
        mismatch=FIELD_MISMATCH,
    ),
    "loop-survey": Scenario(
        name="loop-survey",
        description=(
            "a 150 m block of north-south lines 20 m apart and east-west cross lines at 0.6 m/s "
            "and 12 m depth over the seabed-survey's terrain, about 76 min per block, 2 h; the "
            "magnetometer's heading error varies slowly (0.5 deg amplitude, 4 h period): "
            "drift for terrain loop closures to remove"
        ),
        base_duration_s=7200.0,
        start_depth=12.0,
        start_heading_deg=0.0,
        legs=_loop_survey_legs,
        current=Current(speed=0.1, towards_deg=60.0, variation=0.03, period_s=1800.0),
        seabed=LOOP_TERRAIN,
        mismatch=FIELD_MISMATCH,
        mag_heading_drift=HeadingDrift(amplitude_deg=0.5, period_s=14400.0),
    ),
    "mag-calibration": Scenario(
        name="mag-calibration",
        description=(
            "two slow turns through eight headings at 5 m depth, 330 s, with an uncalibrated "
            "magnetometer (hard iron about 500 nT, soft iron a few per cent): data for an "
            "iron calibration"
        ),
        base_duration_s=330.0,
        start_depth=5.0,
        start_heading_deg=0.0,
        legs=_mag_calibration_legs,
        current=Current(speed=0.05, towards_deg=200.0),
        seabed=Seabed(depth=12.0),
        mismatch=FIELD_MISMATCH,
        hard_iron=np.array([400e-9, -250e-9, 150e-9]),
        soft_iron=np.array([[1.03, 0.02, 0.0], [0.02, 0.98, 0.01], [0.0, 0.01, 1.0]]),
    ),
    "identification": Scenario(
        name="identification",
        description=(
            "a system-identification run of about 240 s at 4-6 m depth: surge force steps from "
            "8 to 80 % and reversed, sway steps, turns at 0.3-0.9 m/s, heading and depth steps; "
            "data for `hydronav calibrate model`"
        ),
        base_duration_s=240.0,
        start_depth=4.0,
        start_heading_deg=0.0,
        legs=_identification_legs,
        current=Current(speed=0.05, towards_deg=30.0),
        seabed=Seabed(depth=15.0, undulation=0.3, wavelength=40.0),
        mismatch=FIELD_MISMATCH,
    ),
    "torpedo-survey": Scenario(
        name="torpedo-survey",
        description=(
            "a REMUS-100 class torpedo AUV (packaged vehicle remus100) steered by its fins: "
            "four 200 m lines 40 m apart at 1.5 m/s and 10 m depth, 10 min, 0.1 m/s current; "
            "recorded as such a vehicle records: the IMU's AHRS orientation and no "
            "magnetometer topic, Water Linked's dvl_msgs DVL and dead reckoning, the fins and "
            "propeller in one controller message"
        ),
        base_duration_s=600.0,
        start_depth=10.0,
        start_heading_deg=90.0,
        legs=_torpedo_survey_legs,
        current=Current(speed=0.1, towards_deg=200.0),
        seabed=Seabed(depth=25.0, slope_n=0.01, undulation=0.5, wavelength=60.0),
        mismatch=TORPEDO_MISMATCH,
        vehicle="remus100",
        recording=Recording(
            heading=HeadingTopics.AHRS,
            dvl=DvlMessage.DVL_MSGS,
            commands=CommandMessage.CUSTOM,
            ahrs=AhrsErrors(),
        ),
    ),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; ScenarioError naming the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        known = ", ".join(sorted(SCENARIOS))
        raise ScenarioError(f"unknown scenario {name!r}: choose one of {known}") from None
