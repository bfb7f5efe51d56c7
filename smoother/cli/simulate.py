"""``hydronav simulate``: write a simulated mission (ROS bag + truth) to a folder."""

from __future__ import annotations

import signal
import time
from dataclasses import replace
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TypeVar

import click
import numpy as np

from smoother.config.packaged import packaged_vehicles_line
from smoother.errors import ScenarioError
from smoother.simulate.options import (
    DANCES,
    TRUTH_FILE_RATE_HZ,
    BagFormat,
    DvlMessage,
    Quirks,
    checked_quirks,
)
from smoother.simulate.recording_options import CommandMessage, HeadingTopics, Recording
from smoother.simulate.scenarios import SCENARIOS, Scenario, get_scenario
from smoother.simulate.truth_vehicle import CoefficientOffsets

if TYPE_CHECKING:
    from smoother.config.model import Config
    from smoother.simulate.mag_dance import Iron
    from smoother.simulate.recording import MissionSummary

_Choice = TypeVar("_Choice", BagFormat, DvlMessage, HeadingTopics, CommandMessage)


@click.command("simulate")
@click.option(
    "--scenario",
    "scenario",
    required=True,
    help=f"Scenario to fly: {', '.join(sorted(SCENARIOS))}; or a magnetometer calibration "
    f"recording: {', '.join(DANCES)}.",
)
@click.option("--seed", type=int, required=True, help="Seed of every random error (>= 0).")
@click.option(
    "--duration",
    "duration_s",
    type=float,
    default=None,
    help="Mission length in seconds (default: the scenario's; longer repeats its legs).",
)
@click.option(
    "--format",
    "bag_format",
    default=BagFormat.ROS2_MCAP.value,
    show_default=True,
    help="Bag format: ros1 (a .bag), ros2-sqlite3, ros2-mcap (zstd chunks).",
)
@click.option(
    "--perfect-sensors",
    is_flag=True,
    help="No noise, biases, DVL faults or transport delays.",
)
@click.option(
    "--no-mismatch",
    is_flag=True,
    help="Truth vehicle = navigation model (no added coupling, lag or thrust loss).",
)
@click.option(
    "--dvl-message",
    default=None,
    help="DVL message: twist (TwistWithCovarianceStamped on /dvl/twist), a50 (the A50 ROS 1 "
    "driver's on /dvl/data) or dvl-msgs (Water Linked's ROS 2 dvl_msgs/DVL and DVLDR). "
    "Default: the scenario's (twist, dvl-msgs for torpedo-survey).",
)
@click.option(
    "--heading",
    "heading",
    default=None,
    help="Heading topics: magnetometer (/imu/mag), ahrs (the IMU message's own AHRS "
    "orientation, no magnetometer topic) or both. Default: the scenario's.",
)
@click.option(
    "--ahrs-heading-bias",
    "ahrs_heading_bias_deg",
    type=float,
    default=None,
    help="A constant offset of the simulated AHRS's heading, deg (with --heading ahrs or both).",
)
@click.option(
    "--command-message",
    "command_message",
    default=None,
    help="Actuator inputs: array (Float64MultiArray) or custom (one controller message with "
    "fin[] in deg and thruster in percent). Default: the scenario's.",
)
@click.option(
    "--truth-rate",
    "truth_rate_hz",
    type=float,
    default=TRUTH_FILE_RATE_HZ,
    show_default=True,
    help="Rate of truth.tum and truth.csv, Hz (must divide the integration rate).",
)
@click.option(
    "--gyro-unit",
    default="rad/s",
    show_default=True,
    help="Quirk: unit of the IMU's angular_velocity (rad/s or deg/s).",
)
@click.option(
    "--accel-unit",
    default="m/s^2",
    show_default=True,
    help="Quirk: unit of the IMU's linear_acceleration (m/s^2 or g).",
)
@click.option(
    "--pressure-unit",
    default="Pa",
    show_default=True,
    help="Quirk: unit of /pressure's fluid_pressure (Pa, hPa, kPa, mbar, bar).",
)
@click.option("--zero-imu-stamps", is_flag=True, help="Quirk: every IMU header stamp is zero.")
@click.option(
    "--clock-offset",
    "clock_offsets",
    multiple=True,
    metavar="ROLE=SECONDS",
    help="Quirk: ROLE's header stamps (imu, magnetometer, dvl, depth) run SECONDS ahead "
    "of the others' clock; repeatable.",
)
@click.option(
    "--dvl-rotation",
    default="0,0,0",
    show_default=True,
    metavar="ROLL,PITCH,YAW",
    help="Quirk: the DVL is mounted rotated by these angles (deg) from the configured "
    "mounting; config.toml keeps the configured one.",
)
@click.option(
    "--state-true-mounting",
    is_flag=True,
    help="config.toml states the DVL's true (rotated) mounting.",
)
@click.option(
    "--dvl-head-rotated",
    is_flag=True,
    help="The --dvl-rotation is the transducer head's own: the beams turn with the "
    "velocity frame (default: a driver's frame convention, the beams unturned).",
)
@click.option(
    "--imu-orientation",
    is_flag=True,
    help="The IMU message carries the true orientation (instead of covariance[0] = -1).",
)
@click.option(
    "--truth-offsets",
    "truth_offsets",
    default=None,
    metavar="LOW:HIGH",
    help="The truth vehicle's added mass, damping and CB height each off the configured "
    "value by a fraction in [LOW, HIGH] with a random sign (drawn from --truth-seed).",
)
@click.option(
    "--truth-seed",
    type=click.IntRange(min=0),
    default=None,
    help="Seed of the truth offsets (default --seed): the same vehicle in several missions.",
)
@click.option(
    "--iron",
    default=None,
    metavar="HARD:SOFT",
    help="Uncalibrated magnetometer iron: hard iron of HARD times the field in a random "
    "direction, soft iron I + S with |S| up to SOFT (drawn from --seed).",
)
@click.option(
    "--with-imu",
    is_flag=True,
    help="Magnetometer calibration recordings: record the IMU too.",
)
@click.option(
    "--config",
    "config_path",
    type=click.Path(path_type=Path),
    default=None,
    help="Vehicle and sensor configuration file (default: the packaged Falcon).",
)
@click.option(
    "--vehicle",
    "vehicle",
    default=None,
    help=f"A packaged vehicle instead of --config: {packaged_vehicles_line()}.",
)
@click.option(
    "-o",
    "--output",
    "output",
    type=click.Path(path_type=Path),
    required=True,
    help="Output folder (must not exist).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar or summary.")
def simulate(
    *,
    scenario: str,
    seed: int,
    duration_s: float | None,
    bag_format: str,
    perfect_sensors: bool,
    no_mismatch: bool,
    dvl_message: str | None,
    heading: str | None,
    ahrs_heading_bias_deg: float | None,
    command_message: str | None,
    truth_rate_hz: float,
    gyro_unit: str,
    accel_unit: str,
    pressure_unit: str,
    zero_imu_stamps: bool,
    clock_offsets: tuple[str, ...],
    dvl_rotation: str,
    state_true_mounting: bool,
    dvl_head_rotated: bool,
    imu_orientation: bool,
    truth_offsets: str | None,
    truth_seed: int | None,
    iron: str | None,
    with_imu: bool,
    config_path: Path | None,
    vehicle: str | None,
    output: Path,
    quiet: bool,
) -> None:
    """Simulate a mission and write the bag, truth.tum, truth.csv, config.toml, scenario.json."""
    from smoother.config.loader import load_config
    from smoother.config.packaged import packaged_vehicle_path

    if vehicle is not None and config_path is not None:
        raise click.UsageError("give either --config or --vehicle, not both")
    if vehicle is not None:
        config_path = packaged_vehicle_path(vehicle)
    config = None if config_path is None else load_config(config_path)
    if scenario in DANCES:
        _dance(
            scenario,
            seed=seed,
            duration_s=duration_s,
            iron=iron,
            with_imu=with_imu,
            config=config,
            output=output,
            bag_format=bag_format,
            quiet=quiet,
        )
        return
    chosen: str | Scenario = scenario
    if iron is not None:
        from smoother.simulate.mission import default_config

        drawn = _iron(iron, seed, config or default_config())
        chosen = replace(
            get_scenario(scenario), hard_iron=drawn.hard_iron, soft_iron=drawn.soft_iron
        )
    quirks = checked_quirks(
        Quirks(
            gyro_unit=gyro_unit,
            accel_unit=accel_unit,
            pressure_unit=pressure_unit,
            zero_imu_stamps=zero_imu_stamps,
            clock_offsets_s=tuple(_clock_offset(v) for v in clock_offsets),
            dvl_rotation_rpy_deg=_angles(dvl_rotation),
            state_true_mounting=state_true_mounting,
            dvl_head_rotated=dvl_head_rotated,
            imu_orientation=imu_orientation,
        )
    )
    start = time.perf_counter()
    previous = signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        summary = _run(
            output,
            chosen,
            seed=seed,
            duration_s=duration_s,
            bag_format=_choice(BagFormat, bag_format, "--format"),
            perfect_sensors=perfect_sensors,
            mismatch=not no_mismatch,
            config=config,
            dvl_message=(
                None if dvl_message is None else _choice(DvlMessage, dvl_message, "--dvl-message")
            ),
            recording=_recording(scenario, heading, ahrs_heading_bias_deg, command_message),
            truth_rate_hz=truth_rate_hz,
            quirks=quirks,
            truth_offsets=(
                None
                if truth_offsets is None
                else _offsets(truth_offsets, seed if truth_seed is None else truth_seed)
            ),
            quiet=quiet,
        )
    finally:
        signal.signal(signal.SIGTERM, previous)
    if not quiet:
        counts = ", ".join(f"{topic} {n}" for topic, n in summary.message_counts.items())
        click.echo(
            f"wrote {summary.folder} ({summary.info['duration_s']:g} s simulated in "
            f"{time.perf_counter() - start:.1f} s): {counts}"
        )


def _choice(enum: type[_Choice], value: str, option: str) -> _Choice:
    """The member of ``enum`` called ``value``; a one-line ScenarioError otherwise."""
    try:
        return enum(value)
    except ValueError:
        known = ", ".join(m.value for m in enum)
        raise ScenarioError(f"unknown {option} {value!r}: choose one of {known}") from None


def _recording(
    scenario: str, heading: str | None, bias_deg: float | None, commands: str | None
) -> Recording | None:
    """The scenario's recording with the options' changes (None: the scenario's as it is)."""
    if heading is None and bias_deg is None and commands is None:
        return None
    if scenario not in SCENARIOS:
        return None  # write_mission names the unknown scenario
    recording = SCENARIOS[scenario].recording
    if heading is not None:
        recording = replace(recording, heading=_choice(HeadingTopics, heading, "--heading"))
    if commands is not None:
        recording = replace(
            recording, commands=_choice(CommandMessage, commands, "--command-message")
        )
    if bias_deg is not None:
        if not recording.has_ahrs:
            raise ScenarioError("--ahrs-heading-bias needs --heading ahrs or both")
        recording = replace(recording, ahrs=replace(recording.ahrs, heading_bias_deg=bias_deg))
    return recording


def _clock_offset(value: str) -> tuple[str, float]:
    """``ROLE=SECONDS`` of ``--clock-offset``; a one-line ScenarioError otherwise."""
    role, _, seconds = value.partition("=")
    try:
        return role.strip(), float(seconds)
    except ValueError:
        raise ScenarioError(f"--clock-offset {value!r}: give ROLE=SECONDS, e.g. dvl=1000") from None


def _angles(value: str) -> tuple[float, float, float]:
    """``ROLL,PITCH,YAW`` degrees of ``--dvl-rotation``; a one-line ScenarioError otherwise."""
    try:
        roll, pitch, yaw = (float(v) for v in value.split(","))
    except ValueError:
        raise ScenarioError(
            f"--dvl-rotation {value!r}: give ROLL,PITCH,YAW in degrees, e.g. 0,90,0"
        ) from None
    return roll, pitch, yaw


def _iron(value: str, seed: int, config: Config) -> Iron:
    """``HARD:SOFT`` of ``--iron``; a one-line ScenarioError otherwise."""
    from smoother.simulate.mag_dance import Iron

    hard, sep, soft = value.partition(":")
    if config.sensors.mag is None:
        raise ScenarioError("--iron: the configuration has no [sensors.magnetometer]")
    try:
        if not sep:
            raise ValueError
        fractions = float(hard), float(soft)
    except ValueError:
        raise ScenarioError(f"--iron {value!r}: give HARD:SOFT fractions, e.g. 0.5:0.2") from None
    field = float(np.linalg.norm(config.sensors.mag.field_n))
    return Iron.drawn(seed, *fractions, field)


def _dance(
    name: str,
    *,
    seed: int,
    duration_s: float | None,
    iron: str | None,
    with_imu: bool,
    config: Config | None,
    output: Path,
    bag_format: str,
    quiet: bool,
) -> None:
    """Write a magnetometer calibration recording (:mod:`smoother.simulate.mag_dance`)."""
    from smoother.simulate.mag_dance import DEFAULT_DURATION_S, write_dance
    from smoother.simulate.mission import default_config

    base = config or default_config()
    drawn = _iron(iron or "0:0", seed, base)
    bag = write_dance(
        output,
        name,
        seed=seed,
        config=base,
        iron=drawn,
        duration_s=DEFAULT_DURATION_S if duration_s is None else duration_s,
        with_imu=with_imu,
        bag_format=_choice(BagFormat, bag_format, "--format"),
    )
    if not quiet:
        click.echo(f"wrote {bag} with config.toml and scenario.json")


def _offsets(value: str, seed: int) -> CoefficientOffsets:
    """``LOW:HIGH`` of ``--truth-offsets``; a one-line ScenarioError otherwise."""
    low, sep, high = value.partition(":")
    try:
        if not sep:
            raise ValueError
        return CoefficientOffsets.drawn(seed, float(low), float(high))
    except ValueError:
        raise ScenarioError(
            f"--truth-offsets {value!r}: give LOW:HIGH fractions, e.g. 0.2:0.4"
        ) from None


def _exit_on_sigterm(signum: int, frame: FrameType | None) -> None:
    """Turn SIGTERM into SystemExit so the staged output folder is removed on the way out."""
    raise SystemExit(128 + signum)


def _run(output: Path, scenario: str | Scenario, *, quiet: bool, **options: Any) -> MissionSummary:
    """``write_mission`` with a progress bar (one step per 30 s chunk)."""
    from smoother.progress import Progress
    from smoother.simulate.recording import write_mission

    with Progress(enabled=not quiet) as progress:

        def on_chunk(done: int, total: int) -> None:
            if done == 1:
                progress.stage("simulate", total=total)
            progress.advance()

        return write_mission(output, scenario, on_chunk=on_chunk, **options)
