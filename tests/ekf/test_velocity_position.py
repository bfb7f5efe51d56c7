"""The output velocity is the time derivative of the output position, for every estimator.

A filter's position moves by ``R_nb v_b`` in the time update and by its gain times the
innovations in the measurement updates; for a filter whose model holds, the updates
average out and ``d p_n / dt`` equals ``v_n`` on average. A persistent difference
means the updates keep pushing the position: a wrong output conversion, time base or
lever arm, or a model that does not explain the data. The paper-mode kinematic EKF
on data with an accelerometer turn-on bias is such a model (no bias state: the bias
enters ``a_b`` and the velocity, and the DVL updates pull the position back), see
docs/ekf.md; with the bias states (extended mode) or without biases it holds.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from smoother.ekf.estimators import EXTENDED_GATE_PROBABILITY, run_ekf
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.estimate import Estimate
from smoother.simulate import Simulation, run_scenario

DURATION_S = 30.0
ESTIMATORS = [(kind, smooth) for kind in FilterKind for smooth in (False, True)]


@cache
def lake(perfect_sensors: bool) -> Simulation:
    return run_scenario(
        "lake-transect", seed=3, duration_s=DURATION_S, perfect_sensors=perfect_sensors
    )


def mean_position_rate_minus_velocity(estimate: Estimate) -> np.ndarray:
    """Mean over the run of ``(p_k+1 - p_k) / dt - (v_k + v_k+1) / 2``, m/s, NED."""
    dt = np.diff(estimate.t_ns) * 1e-9
    rate = np.diff(estimate.p_n, axis=0) / dt[:, None]
    offset: np.ndarray = np.mean(rate - 0.5 * (estimate.v_n[1:] + estimate.v_n[:-1]), axis=0)
    return offset


def _run(sim: Simulation, kind: FilterKind, smooth: bool, extended: bool) -> Estimate:
    settings = EkfSettings(
        kind=kind,
        smooth=smooth,
        extended=extended,
        use_dvl=True,
        gate_probability=EXTENDED_GATE_PROBABILITY if extended else None,
    )
    return run_ekf(sim.sensor_data, sim.config, settings)


@pytest.mark.parametrize(("kind", "smooth"), ESTIMATORS)
def test_with_bias_states_on_realistic_sensors(kind: FilterKind, smooth: bool) -> None:
    estimate = _run(lake(False), kind, smooth, extended=True)
    offset = mean_position_rate_minus_velocity(estimate)
    assert np.all(np.abs(offset) < 0.005), offset


@pytest.mark.parametrize(("kind", "smooth"), ESTIMATORS)
def test_paper_mode_without_imu_biases(kind: FilterKind, smooth: bool) -> None:
    estimate = _run(lake(True), kind, smooth, extended=False)
    offset = mean_position_rate_minus_velocity(estimate)
    assert np.all(np.abs(offset) < 0.005), offset


def test_paper_mode_kinematic_filter_carries_the_accelerometer_bias_into_velocity() -> None:
    """The documented paper-mode limitation (and what tests/report saw): an offset of
    several cm/s along track, which the RTS pass removes."""
    sim = lake(False)
    filtered = mean_position_rate_minus_velocity(_run(sim, FilterKind.KINEMATIC, False, False))
    smoothed = mean_position_rate_minus_velocity(_run(sim, FilterKind.KINEMATIC, True, False))
    assert np.hypot(*filtered[:2]) > 0.04
    assert np.all(np.abs(smoothed) < 0.005), smoothed
