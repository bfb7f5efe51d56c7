"""Which sensors the smoother uses, and the documented fallbacks when data are missing.

Decisions (each one recorded as a note in the summary):

- IMU: required; a gap longer than ``max_imu_gap_s`` is an
  :class:`~smoother.errors.EstimationError` (preintegrating over it would
  invent minutes of motion): split the mission at the gap.
- DVL: used when enabled, present in the data and the config, and at least one
  report is usable (valid, finite, outside the outages); otherwise the mission
  is navigated without it.
- Thruster inputs (hydrodynamic model): used when enabled and present; the
  input columns must match the configured thrusters, and a vehicle's fins their
  deflections (``[topics.fins]``; without them the model runs without the fins).
- No DVL and no thruster model: nothing measures the velocity, the horizontal
  position is unobservable: EstimationError.
- Heading source (``[sensors] heading_source``, :func:`choose_heading`): ``auto``
  takes the magnetometer, else the AHRS (an IMU's own orientation, or
  ``[topics.ahrs]``), else none; an AHRS whose heading bias is estimated
  (``[sensors.ahrs] heading_bias``) is fused beside the magnetometer too, the one
  heading its bias can be seen against. Without either (or with ``use_mag`` off
  and no AHRS) yaw is anchored only by the initial prior at 0: the trajectory is in
  a frame whose north is the initial heading (documented fallback).
- Depth: without it the vertical position rests on the IMU (and DVL).
- Water current: with DVL reports it is estimated (random walk,
  ``current_random_walk``, zero-mean prior ``current_prior_sigma``). With
  none, it is unobservable (the model factors see only ``v_n - c_n`` and the
  IMU cannot fix the absolute velocity for long): it is held constant at zero
  with ``current_sigma_without_dvl`` (a 1e-5 m/s/sqrt(s) walk keeps the chain
  well-posed), i.e. dead reckoning through the water.
- Model calibration (``calibrate_model``) needs DVL reports: the DVL observes
  the scales directly. Without any, the scales stay at the configured values
  (``surge_model.scales``, ``sway_model.scales``, e.g. from an earlier
  mission's calibration): the IMU alone sees the accelerations they produce
  too weakly, and estimating them from it was measured to degrade the
  navigation (0.1 % of the distance with the true model held, 0.5-2.5 % with
  its scales estimated from the IMU).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.errors import EstimationError
from smoother.graph.keyframes import usable_dvl_rows
from smoother.graph.options import SmootherOptions
from smoother.heading_source import choose_heading
from smoother.navigable import check_minimum_data
from smoother.streams import (
    AttitudeSamples,
    DepthSamples,
    DvlSamples,
    FinAngles,
    MagSamples,
    SensorData,
    ThrusterInputs,
)

Int64Array = NDArray[np.int64]

_NS_PER_S = 1_000_000_000
#: Random walk (m/s/sqrt(s)) of a current held constant (no DVL): keeps the chain well-posed.
_HELD_CURRENT_WALK = 1.0e-5


@dataclass(frozen=True)
class SensorPlan:
    """The streams the graph is built from (``None``: not used) and why.

    ``dvl_rows``: usable DVL rows (empty when the DVL is not used);
    ``calibrate_model``, ``calibrate_dvl_scale``, ``calibrate_dvl_boresight``: estimate
    those globals; ``ahrs``: the AHRS reports fused (``None``: not used);
    ``heading_source``: what gives the absolute heading (``magnetometer``, ``ahrs``,
    ``magnetometer+ahrs`` or ``none``); ``fins``: the fin deflections the model uses;
    ``notes``: one line per decision that changed what is estimated.
    """

    t_start_ns: int
    t_end_ns: int
    dvl: DvlSamples | None
    dvl_rows: Int64Array
    mag: MagSamples | None
    depth: DepthSamples | None
    thrusters: ThrusterInputs | None
    calibrate_model: bool
    calibrate_dvl_scale: bool
    calibrate_dvl_boresight: bool
    current_prior_sigma: float
    current_random_walk: float
    notes: tuple[str, ...]
    ahrs: AttitudeSamples | None = None
    heading_source: str = "none"
    fins: FinAngles | None = None

    @property
    def uses_dvl(self) -> bool:
        """Whether any DVL report is fused."""
        return self.dvl is not None and self.dvl_rows.size > 0


def plan_sensors(data: SensorData, config: Config, options: SmootherOptions) -> SensorPlan:
    """Decide what to fuse (see the module docstring); raises EstimationError if unnavigable."""
    check_minimum_data(data, max_imu_gap_s=options.max_imu_gap_s)
    t_start, t_end = int(data.imu.t_ns[0]), int(data.imu.t_ns[-1])
    notes: list[str] = []
    sensors = config.sensors

    dvl: DvlSamples | None = None
    rows = np.zeros(0, dtype=np.int64)
    if options.use_dvl and data.dvl is not None and sensors.dvl is not None:
        rows = usable_dvl_rows(data.dvl, t_start, t_end, options.dvl_outages_s)
        if rows.size > 0:
            dvl = data.dvl
        else:
            notes.append(
                f"no usable DVL report (of {len(data.dvl)}: invalid, outside the IMU span or in "
                "an outage): navigating without the DVL"
            )
    elif options.use_dvl:
        notes.append("no DVL stream or DVL configuration: navigating without the DVL")

    thrusters: ThrusterInputs | None = None
    if options.use_hydro:
        if data.thrusters is None or len(data.thrusters) == 0:
            notes.append("no thruster inputs: the hydrodynamic model is not used")
        else:
            columns = int(data.thrusters.u.shape[1])
            expected = len(config.vehicle.thrusters)
            if columns != expected:
                raise EstimationError(
                    f"{data.source}: the thruster inputs have {columns} columns but the vehicle "
                    f"{config.vehicle.name!r} has {expected} thrusters: fix the config's "
                    "[[vehicle.thrusters]] or the thruster topic"
                )
            thrusters = data.thrusters
    fins = _fins(data, config, notes) if thrusters is not None else None

    if dvl is None and thrusters is None:
        raise EstimationError(
            f"{data.source}: nothing measures the velocity (no usable DVL report and no thruster "
            "inputs for the hydrodynamic model): the horizontal position is unobservable; "
            "record the DVL or the thruster inputs, or drop --no-dvl/--no-hydro"
        )

    heading = choose_heading(data, config, use_mag=options.use_mag)
    mag, ahrs = heading.mag, heading.ahrs
    notes.extend(heading.notes)

    depth: DepthSamples | None = None
    usable_depth = data.depth is not None and len(data.depth) > 0 and sensors.depth is not None
    if options.use_depth and usable_depth:
        depth = data.depth
    if depth is None:
        notes.append("no depth sensor: the vertical position rests on the IMU")

    calibrate = thrusters is not None and dvl is not None and options.calibrate_model
    if dvl is None:
        notes.append(
            "no DVL: the water current is unobservable and held at zero "
            f"(sigma {options.current_sigma_without_dvl} m/s): dead reckoning through the water"
        )
        if thrusters is not None:
            notes.append(
                "no DVL: the model scales are not calibrated; they stay at (drag, thrust) "
                f"surge {_scales_text(options.surge_model.scales)}, "
                f"sway {_scales_text(options.sway_model.scales)}"
            )
    return SensorPlan(
        t_start_ns=t_start,
        t_end_ns=t_end,
        dvl=dvl,
        dvl_rows=rows if dvl is not None else np.zeros(0, dtype=np.int64),
        mag=mag,
        depth=depth,
        thrusters=thrusters,
        calibrate_model=calibrate,
        calibrate_dvl_scale=options.calibrate_dvl_scale and dvl is not None,
        calibrate_dvl_boresight=options.calibrate_dvl_boresight and dvl is not None,
        current_prior_sigma=(
            options.current_prior_sigma if dvl is not None else options.current_sigma_without_dvl
        ),
        current_random_walk=(
            options.current_random_walk if dvl is not None else _HELD_CURRENT_WALK
        ),
        notes=tuple(notes),
        ahrs=ahrs,
        heading_source=heading.source,
        fins=fins,
    )


def _fins(data: SensorData, config: Config, notes: list[str]) -> FinAngles | None:
    """The fin deflections for the model, or None (with a note when fins are configured)."""
    count = len(config.vehicle.fins)
    if count == 0:
        return None
    if data.fins is None or len(data.fins) == 0:
        notes.append(
            f"the vehicle has {count} fins but the recording no fin inputs: the model runs "
            "without the fins' forces"
        )
        return None
    columns = int(data.fins.angle.shape[1])
    if columns != count:
        raise EstimationError(
            f"{data.source}: the fin inputs have {columns} columns but the vehicle "
            f"{config.vehicle.name!r} has {count} fins: fix [[vehicle.fins]] or [topics.fins]"
        )
    return data.fins


def _scales_text(scales: tuple[float, float]) -> str:
    return f"({scales[0]:.3f}, {scales[1]:.3f})"
