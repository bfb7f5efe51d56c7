"""One simulated mission: set-up, validation and the stream of truth and sensor chunks.

:class:`MissionRun` checks the options, builds the truth vehicle (the
navigation config's vehicle plus the scenario's :class:`Mismatch`), the
controller and guidance, the sensor error models and the navigation config
that goes with the recording, then yields ``(truth chunk, sensor chunk)``
pairs. :func:`run_scenario` collects them in memory; the bag writer streams
them to disk. Both see the same chunks, so the bag holds exactly the
in-memory sensor data.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother import __version__
from smoother.config.model import Config, Convention, Mounting, TopicSpec
from smoother.errors import ScenarioError
from smoother.rotations import R_to_quat_wxyz, R_to_rpy, rpy_to_R
from smoother.simulate.controller import Controller, Guidance
from smoother.simulate.fin_control import FinController
from smoother.simulate.measurements import SensorChunk, SensorSynthesizer, required_sensors
from smoother.simulate.messages import (
    A50_TYPE,
    DVL_A50_TOPIC,
    DVL_TWIST_TOPIC,
    IMU_TOPIC,
    IMU_TYPE,
    MAG_TOPIC,
    MAG_TYPE,
    PRESSURE_TOPIC,
    PRESSURE_TYPE,
    THRUSTER_TOPIC,
    THRUSTER_TYPE,
    TWIST_TYPE,
)
from smoother.simulate.options import NO_QUIRKS, DvlMessage, Quirks, checked_quirks
from smoother.simulate.recorded_streams import (
    WholeThrusterInputs,
    extra_topics,
    recorded_sensors,
    with_recorded_streams,
)
from smoother.simulate.recording_options import STANDARD_RECORDING, CommandMessage, Recording
from smoother.simulate.scenarios import Scenario, get_scenario
from smoother.simulate.sensor_errors import (
    NO_DELAYS,
    PERFECT,
    REALISTIC,
    REALISTIC_DELAYS,
    ErrorStreams,
    HeadingDrift,
)
from smoother.simulate.timing import make_timing
from smoother.simulate.truth import Controls, InitialState, Truth, integrate_truth
from smoother.simulate.truth_vehicle import CoefficientOffsets, truth_vehicle, vehicle_coefficients
from smoother.streams import (
    DepthSamples,
    DvlSamples,
    ImuSamples,
    MagSamples,
    SensorData,
    ThrusterInputs,
)
from smoother.vehicle import HydrodynamicModel, Mismatch

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Integration steps per chunk (30 s at 200 Hz): bounds the memory of a streamed run.
CHUNK_STEPS = 6000


def default_config(vehicle: str = "falcon") -> Config:
    """A packaged vehicle's configuration (``smoother/data/vehicles/<vehicle>.toml``)."""
    from smoother.config.loader import load_config
    from smoother.config.packaged import packaged_vehicle_path

    return load_config(packaged_vehicle_path(vehicle))


def simulator_topics(
    dvl_message: DvlMessage,
    thruster_delay_ns: int,
    recording: Recording = STANDARD_RECORDING,
    fins: int = 0,
) -> dict[str, TopicSpec]:
    """The ``[topics]`` of a simulated recording (what ingestion needs to read it)."""
    dvl = (
        TopicSpec("dvl", DVL_TWIST_TOPIC, TWIST_TYPE, Convention.ENU_FLU)
        if dvl_message is DvlMessage.TWIST
        else TopicSpec("dvl", DVL_A50_TOPIC, A50_TYPE, Convention.ENU_FLU)
    )
    imu_options: dict[str, object] = {}
    if recording.has_ahrs and recording.ahrs.north == "magnetic":
        imu_options["north"] = "magnetic"
    topics = {
        "imu": TopicSpec("imu", IMU_TOPIC, IMU_TYPE, Convention.ENU_FLU, options=imu_options),
        "magnetometer": TopicSpec("magnetometer", MAG_TOPIC, MAG_TYPE, Convention.ENU_FLU),
        "dvl": dvl,
        "depth": TopicSpec("depth", PRESSURE_TOPIC, PRESSURE_TYPE, unit="Pa"),
        "thrusters": TopicSpec(
            "thrusters",
            THRUSTER_TOPIC,
            THRUSTER_TYPE,
            time_offset_ns=-thruster_delay_ns,
            options={"stamp": "log"},
        ),
    }
    if not recording.has_magnetometer:
        del topics["magnetometer"]
    topics.update(extra_topics(dvl_message, recording, fins, thruster_delay_ns))
    return topics


@dataclass(frozen=True)
class ImuBiasTruth:
    """The true IMU biases at the IMU instants, IMU frame (rad/s, m/s^2)."""

    t_ns: Int64Array
    gyro_bias: FloatArray
    accel_bias: FloatArray


@dataclass(frozen=True)
class Simulation:
    """A simulated mission in memory.

    ``config``: the navigation configuration (what ``config.toml`` holds: the
    vehicle and sensors without the truth mismatch, plus the topics).
    ``truth``: columnar truth on the integration grid (>= 200 Hz).
    ``sensor_data``: what ingestion produces from the bag (hydronav
    conventions: sensor frames with FRD axes, depth in metres, DVL validity,
    thruster inputs at their measurement stamps).
    ``info``: what ``scenario.json`` holds. ``imu_bias``: the true IMU biases.
    """

    config: Config
    truth: Truth
    sensor_data: SensorData
    info: dict[str, Any]
    imu_bias: ImuBiasTruth = field(repr=False)


class MissionRun:
    """Validated set-up of one simulation, and the generator of its chunks."""

    def __init__(
        self,
        name: str | Scenario,
        *,
        seed: int,
        duration_s: float | None = None,
        perfect_sensors: bool = False,
        mismatch: bool = True,
        config: Config | None = None,
        dvl_outages_s: Sequence[tuple[float, float]] = (),
        dvl_message: DvlMessage | None = None,
        quirks: Quirks = NO_QUIRKS,
        truth_offsets: CoefficientOffsets | None = None,
        recording: Recording | None = None,
    ) -> None:
        self.scenario: Scenario = name if isinstance(name, Scenario) else get_scenario(name)
        self.recording = self.scenario.recording if recording is None else recording
        if dvl_message is None:
            dvl_message = self.recording.dvl or DvlMessage.TWIST
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise ScenarioError(f"seed must be a non-negative integer, got {seed!r}")
        duration = self.scenario.base_duration_s if duration_s is None else float(duration_s)
        if not math.isfinite(duration) or duration <= 0.0:
            raise ScenarioError(
                f"duration must be a positive number of seconds, got {duration_s!r}"
            )
        self.seed = int(seed)
        self.duration_s = duration
        self.perfect_sensors = perfect_sensors
        self.dvl_message = dvl_message
        self.quirks = checked_quirks(quirks)
        base = default_config(self.scenario.vehicle) if config is None else config
        #: the configuration the navigation one is copied from (config.toml keeps its words)
        self.base_config = base
        mag_spec, dvl_spec, _ = required_sensors(base)
        R_dvl_rotation = rpy_to_R(*np.deg2rad(self.quirks.dvl_rotation_rpy_deg))
        self.timing = make_timing(base.sensors, duration)
        levels = PERFECT if perfect_sensors else REALISTIC
        delays = NO_DELAYS if perfect_sensors else REALISTIC_DELAYS
        thruster_delay_ns = round(delays.thrusters * 1e9)
        sensors = base.sensors
        if self.quirks.state_true_mounting and self.quirks.dvl_rotated:
            true_mounting = Mounting(
                dvl_spec.mounting.R_b_s @ R_dvl_rotation, dvl_spec.mounting.t_b_s
            )
            sensors = replace(sensors, dvl=replace(dvl_spec, mounting=true_mounting))
        sensors, origin = recorded_sensors(sensors, self.recording, mag_spec, base.origin)
        self.config = Config(
            vehicle=base.vehicle,
            sensors=sensors,
            topics=simulator_topics(
                dvl_message, thruster_delay_ns, self.recording, len(base.vehicle.fins)
            ),
            origin=origin,
            source=None,
        )
        self.mismatch_levels = self.scenario.mismatch if mismatch else None
        self.truth_offsets = truth_offsets
        truth = (
            base.vehicle if truth_offsets is None else truth_vehicle(base.vehicle, truth_offsets)
        )
        self.mismatch: Mismatch = (
            self.scenario.mismatch.for_vehicle(truth) if mismatch else Mismatch()
        )
        self.model = HydrodynamicModel(truth, self.mismatch)
        # the scenario's outages are sensor faults; outages asked for explicitly always apply
        outages = [] if perfect_sensors else list(self.scenario.outages(duration))
        for segment in dvl_outages_s:
            start, end = (float(v) for v in segment)
            if not (0.0 <= start < end):
                raise ScenarioError(
                    f"DVL outage {segment!r}: give (start, end) seconds with 0 <= start < end"
                )
            outages.append((start, min(end, duration)))
        self.outages_s = tuple(sorted(outages))
        self.streams = ErrorStreams(self.seed)
        self.sensors = SensorSynthesizer(
            Config(vehicle=base.vehicle, sensors=base.sensors, topics=self.config.topics),
            self.timing,
            self.scenario.seabed,
            levels=levels,
            delays=delays,
            streams=self.streams,
            dvl_message=dvl_message,
            outages_s=self.outages_s,
            hard_iron=self.scenario.hard_iron,
            soft_iron=self.scenario.soft_iron,
            R_dvl_rotation=R_dvl_rotation,
            head_rotated=self.quirks.dvl_head_rotated,
            recording=self.recording,
            seed=self.seed,
            heading_drift=self.scenario.mag_heading_drift if levels.mag_iron else None,
        )
        self._delays = delays
        command_rate_hz = 1e9 / (self.timing.command_every * self.timing.step_ns)
        self._controller: Controls = (
            FinController(base.vehicle, command_rate_hz)
            if base.vehicle.fins
            else Controller(base.vehicle, command_rate_hz)
        )
        if self.recording.commands is CommandMessage.CUSTOM:
            self._controller = WholeThrusterInputs(self._controller, len(base.vehicle.thrusters))
        heading = math.radians(self.scenario.start_heading_deg)
        self._guidance = Guidance(self.scenario.plan(duration), heading, self.scenario.start_depth)
        self._initial = InitialState(
            p_n=np.array([0.0, 0.0, self.scenario.start_depth]),
            q_nb_wxyz=R_to_quat_wxyz(rpy_to_R(0.0, 0.0, heading)),
            nu=np.zeros(6),
            thruster_forces=np.zeros(len(base.vehicle.thrusters)),
        )

    def chunks(self, chunk_steps: int = CHUNK_STEPS) -> Iterator[tuple[int, Truth, SensorChunk]]:
        """``(first grid step, truth chunk, sensor chunk)`` over the whole mission."""
        truth_chunks = integrate_truth(
            self.model,
            self._controller,
            self._guidance,
            current=self.scenario.current,
            timing=self.timing,
            initial=self._initial,
            chunk_steps=chunk_steps,
        )
        for k0, truth in zip(range(0, self.timing.n_steps, chunk_steps), truth_chunks, strict=True):
            last = k0 + chunk_steps >= self.timing.n_steps
            yield k0, truth, self.sensors.chunk(truth, k0, last=last)
        self.sensors.dvl_pings.close()

    def info(self) -> dict[str, Any]:
        """What scenario.json holds (complete once :meth:`chunks` has run)."""
        s, sc, t = self.sensors, self.scenario, self.timing
        epoch = t.epoch_ns
        mm = self.mismatch
        return {
            "scenario": sc.name,
            "description": sc.description,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "perfect_sensors": self.perfect_sensors,
            "hydronav_version": __version__,
            "epoch_ns": epoch,
            "integration_rate_hz": 1e9 / t.step_ns,
            "vehicle": self.config.vehicle.name,
            "mismatch": {
                "levels": (None if self.mismatch_levels is None else asdict(self.mismatch_levels)),
                "added_mass_offdiag": np.asarray(mm.added_mass_offdiag).tolist(),
                "linear_damping_coupling": np.asarray(mm.linear_damping_coupling).tolist(),
                "quadratic_damping_speed_gain_s_m": mm.quadratic_damping_speed_gain,
                "thrust_loss_per_speed_s_m": mm.thrust_loss_per_speed,
                "thruster_time_constant_s": mm.thruster_time_constant,
            },
            "truth_vehicle": {
                "offsets": None if self.truth_offsets is None else self.truth_offsets.to_json(),
                **vehicle_coefficients(self.model.vehicle),
            },
            "current": sc.current.to_json(),
            "imu": {
                "gyro_bias_turn_on_rad_s": s.imu_errors.gyro_bias0.tolist(),
                "accel_bias_turn_on_m_s2": s.imu_errors.accel_bias0.tolist(),
                "gyro_bias_final_rad_s": s.imu_errors.gyro_bias.tolist(),
                "accel_bias_final_m_s2": s.imu_errors.accel_bias.tolist(),
            },
            "magnetometer": {
                "hard_iron_T": np.asarray(s.mag_hard_iron).tolist(),
                "soft_iron": np.asarray(s.mag_soft_iron).tolist(),
                **_heading_drift_info(sc.mag_heading_drift if s.levels.mag_iron else None),
            },
            "quirks": self.quirks.to_json(),
            "recording": self.recording.to_json(),
            "dvl": {
                "message": self.dvl_message.value,
                "true_mounting_rpy_deg": np.rad2deg(R_to_rpy(s.dvl_truth_mounting.R_b_s)).tolist(),
                "scale_error": s.dvl_scale_error,
                "misalignment_rpy_deg": np.rad2deg(s.dvl_misalignment_rpy).tolist(),
                "outage_segments_s": [list(seg) for seg in self.outages_s],
                "random_dropouts_s": [
                    [(a - epoch) * 1e-9, (b - epoch) * 1e-9] for a, b in s.dvl_pings.random_gaps_ns
                ],
                "pings": dict(s.counts),
                "seabed": sc.seabed.to_json(),
            },
            "transport_delays_s": {
                "imu": list(self._delays.imu),
                "dvl": list(self._delays.dvl),
                "depth": list(self._delays.depth),
                "thrusters": self._delays.thrusters,
            },
        }


def sensor_data_from_chunks(
    run: MissionRun, chunks: Sequence[SensorChunk]
) -> tuple[SensorData, ImuBiasTruth]:
    """The :class:`SensorData` ingestion reads from the recording of ``chunks``."""
    _, dvl_spec, _ = required_sensors(run.config)

    def cat(arrays: list[Any]) -> Any:
        return np.concatenate(arrays)

    imu = [c.imu for c in chunks]
    dvl = [c.dvl for c in chunks]
    t_dvl = cat([d.t_ns for d in dvl])
    n_dvl = t_dvl.shape[0]
    twist = run.dvl_message is DvlMessage.TWIST
    cov = (
        np.broadcast_to(np.eye(3) * dvl_spec.noise_sigma**2, (n_dvl, 3, 3)).copy()
        if twist
        else np.full((n_dvl, 3, 3), np.nan)
    )
    thruster_offset = run.config.topics["thrusters"].time_offset_ns
    n_thrusters = len(run.config.vehicle.thrusters)
    commands_u = cat([c.commands.u for c in chunks])
    commands_t = cat([c.commands.log_ns for c in chunks]) + thruster_offset
    data = SensorData(
        imu=ImuSamples(
            t_ns=cat([c.t_ns for c in imu]),
            f_imu=cat([c.f_imu for c in imu]),
            omega_imu=cat([c.omega_imu for c in imu]),
        ),
        mag=MagSamples(
            t_ns=cat([c.mag.t_ns for c in chunks]), m_mag=cat([c.mag.m_mag for c in chunks])
        ),
        dvl=DvlSamples(
            t_ns=t_dvl,
            v_dvl=cat([d.v_dvl for d in dvl]),
            cov_dvl=cov,
            valid=cat([d.valid for d in dvl]),
            altitude=np.full(n_dvl, np.nan) if twist else cat([d.altitude for d in dvl]),
            beam_ranges=np.zeros((n_dvl, 0)) if twist else cat([d.beam_ranges for d in dvl]),
        ),
        depth=DepthSamples(
            t_ns=cat([c.depth.t_ns for c in chunks]), depth=cat([c.depth.depth for c in chunks])
        ),
        thrusters=ThrusterInputs(t_ns=commands_t, u=commands_u[:, :n_thrusters]),
        source=f"simulated {run.scenario.name} seed {run.seed}",
    )
    data = with_recorded_streams(
        data, run.config, run.recording, chunks, commands=(commands_t, commands_u)
    )
    bias = ImuBiasTruth(
        t_ns=data.imu.t_ns,
        gyro_bias=cat([c.gyro_bias for c in imu]),
        accel_bias=cat([c.accel_bias for c in imu]),
    )
    return data, bias


def _heading_drift_info(drift: HeadingDrift | None) -> dict[str, object]:
    """The magnetometer's heading drift for scenario.json (nothing when there is none)."""
    if drift is None or drift.amplitude_deg == 0.0:
        return {}
    return {"heading_drift": {"amplitude_deg": drift.amplitude_deg, "period_s": drift.period_s}}


def run_scenario(
    name: str | Scenario,
    *,
    seed: int,
    duration_s: float | None = None,
    perfect_sensors: bool = False,
    mismatch: bool = True,
    config: Config | None = None,
    dvl_outages_s: Sequence[tuple[float, float]] = (),
    dvl_message: DvlMessage | None = None,
    quirks: Quirks = NO_QUIRKS,
    truth_offsets: CoefficientOffsets | None = None,
    recording: Recording | None = None,
) -> Simulation:
    """Simulate scenario ``name`` in memory (no bag I/O).

    ``name`` is a registered scenario's name or a :class:`Scenario` itself (e.g. a
    registered one with another current: ``dataclasses.replace(SCENARIOS["survey"],
    current=Current(speed=0.2, towards_deg=60.0))``).

    ``duration_s`` defaults to the scenario's own; ``perfect_sensors`` turns
    off noise, biases, DVL faults and transport delays; ``mismatch = False``
    makes the truth vehicle equal to the navigation model; ``config`` replaces
    the packaged Falcon; ``dvl_outages_s`` adds DVL outage segments (seconds
    from the start, kept even with perfect sensors); ``quirks`` are wrong
    conventions of the recording (:class:`~smoother.simulate.options.Quirks`:
    only the DVL rotation changes ``sensor_data``, the others the bag alone);
    ``truth_offsets`` moves the truth vehicle's coefficients away from the configured ones
    (:mod:`smoother.simulate.truth_vehicle`).
    ``recording`` what it carries (default: the scenario's,
    :class:`~smoother.simulate.recording_options.Recording`); ``dvl_message`` (default:
    the recording's) the DVL message.
    """
    run = MissionRun(
        name,
        seed=seed,
        duration_s=duration_s,
        perfect_sensors=perfect_sensors,
        mismatch=mismatch,
        config=config,
        dvl_outages_s=dvl_outages_s,
        dvl_message=dvl_message,
        quirks=quirks,
        truth_offsets=truth_offsets,
        recording=recording,
    )
    truth_chunks: list[Truth] = []
    sensor_chunks: list[SensorChunk] = []
    for _, truth, sensors in run.chunks():
        truth_chunks.append(truth)
        sensor_chunks.append(sensors)
    data, bias = sensor_data_from_chunks(run, sensor_chunks)
    return Simulation(
        config=run.config,
        truth=Truth.concatenate(truth_chunks),
        sensor_data=data,
        info=run.info(),
        imu_bias=bias,
    )
