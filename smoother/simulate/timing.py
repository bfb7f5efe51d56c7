"""The simulation's time grid: integration steps, IMU and thruster-command instants.

The truth is integrated on a uniform grid of ``step_ns`` (at least 200 Hz).
The grid is aligned so that the sensors with a fixed clock fall on it: IMU
(and magnetometer, the same Xsens unit) samples on every ``imu_every``-th step
starting half an IMU period in, thruster commands on every
``command_every``-th step from the start. The two never coincide, so an IMU
sample never sits on the discontinuity of a held input. DVL and depth
instants fall between grid points and take the truth by interpolation
(:meth:`smoother.simulate.truth.Truth.at`).

Stamps are integer nanoseconds since the Unix epoch; the mission starts at
``EPOCH_NS`` (14 Nov 2023 22:13:20 UTC) so that stamps look like a recording.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Sensors
from smoother.errors import ScenarioError

#: Mission start, ns since the Unix epoch.
EPOCH_NS = 1_700_000_000 * 1_000_000_000
#: The longest integration step, ns (200 Hz).
MAX_STEP_NS = 5_000_000


@dataclass(frozen=True)
class Timing:
    """Integration grid ``t_k = epoch_ns + k step_ns`` for ``k = 0..n_steps``."""

    epoch_ns: int
    step_ns: int
    n_steps: int
    imu_every: int
    imu_offset: int
    command_every: int

    @property
    def step_s(self) -> float:
        """Integration step, s."""
        return self.step_ns * 1e-9

    @property
    def end_ns(self) -> int:
        """Stamp of the last grid point."""
        return self.epoch_ns + self.n_steps * self.step_ns

    def stamps(self, first: int, last: int) -> NDArray[np.int64]:
        """Grid stamps of steps ``first..last`` inclusive."""
        return self.epoch_ns + np.arange(first, last + 1, dtype=np.int64) * self.step_ns


def period_ns(rate_hz: float, what: str) -> int:
    """The sampling period of ``rate_hz`` in whole nanoseconds (ScenarioError if it has none)."""
    if not rate_hz > 0.0:
        raise ScenarioError(f"{what}: rate_hz must be positive, got {rate_hz}")
    exact = 1e9 / rate_hz
    period = round(exact)
    if abs(exact - period) > 1e-3:
        raise ScenarioError(
            f"{what}: rate_hz {rate_hz:g} has no period of whole nanoseconds; "
            "choose a rate that divides 1e9 (e.g. 100, 125, 200, 400)"
        )
    return period


def make_timing(sensors: Sensors, duration_s: float) -> Timing:
    """The grid for ``duration_s`` seconds given the IMU and thruster-command rates."""
    if sensors.thrusters is None:
        raise ScenarioError(
            "configuration has no [sensors.thrusters]: the simulator records thruster "
            "inputs and needs their rate_hz"
        )
    imu_period = period_ns(sensors.imu.rate_hz, "sensors.imu")
    command_period = period_ns(sensors.thrusters.rate_hz, "sensors.thrusters")
    imu_every = 2
    while imu_period // imu_every > MAX_STEP_NS or imu_period % imu_every:
        imu_every += 2
        if imu_every > 1000:
            raise ScenarioError(
                f"sensors.imu: rate_hz {sensors.imu.rate_hz:g} gives no integration step "
                "of whole nanoseconds; choose a rate that divides 1e9"
            )
    step = imu_period // imu_every
    if command_period % imu_period:
        raise ScenarioError(
            f"sensors.thrusters: rate_hz {sensors.thrusters.rate_hz:g} must divide the IMU rate "
            f"{sensors.imu.rate_hz:g} Hz (the simulator puts commands on the IMU clock)"
        )
    n_steps = round(duration_s * 1e9 / step)
    if n_steps < 1:
        raise ScenarioError(f"duration {duration_s} s is shorter than one integration step")
    return Timing(
        epoch_ns=EPOCH_NS,
        step_ns=step,
        n_steps=n_steps,
        imu_every=imu_every,
        imu_offset=imu_every // 2,
        command_every=command_period // step,
    )
