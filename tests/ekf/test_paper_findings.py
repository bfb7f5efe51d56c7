"""The paper's findings on the simulated lake transect (model mismatch, realistic sensors).

The numbers of docs/results.md come from ``scripts/paper_figures.py`` on the
same scenario; these bounds leave a margin around them and fail if either
filter regresses to what a broken model or Jacobian would give.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from smoother.ekf.estimators import EXTENDED_GATE_PROBABILITY, run_ekf
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.estimate import Estimate
from smoother.simulate import Simulation, run_scenario

pytestmark = pytest.mark.slow


@cache
def lake_transect() -> Simulation:
    return run_scenario("lake-transect", seed=1, mismatch=True)


def _rms_percent(estimate: Estimate, sim: Simulation) -> tuple[float, float]:
    truth = sim.truth.at(estimate.t_ns)
    e = estimate.p_n[:, :2] - truth.p_n[:, :2]
    distance = float(np.sum(np.hypot(*np.diff(truth.p_n[:, :2], axis=0).T)))
    rms = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    return rms, 100.0 * rms / distance


def _extended(kind: FilterKind, *, dvl: bool, smooth: bool = False) -> EkfSettings:
    return EkfSettings(
        kind=kind,
        extended=True,
        use_dvl=dvl,
        smooth=smooth,
        gate_probability=EXTENDED_GATE_PROBABILITY,
    )


def test_hydrodynamic_ekf_navigates_without_the_dvl() -> None:
    """Fig. 6: the model-aided filter without DVL stays within a few % of distance, while
    the same IMU without any velocity aiding diverges."""
    sim = lake_transect()
    hydro = run_ekf(sim.sensor_data, sim.config, _extended(FilterKind.HYDRODYNAMIC, dvl=False))
    kinematic = run_ekf(sim.sensor_data, sim.config, _extended(FilterKind.KINEMATIC, dvl=True))
    inertial_only = run_ekf(sim.sensor_data, sim.config, _extended(FilterKind.KINEMATIC, dvl=False))
    _, hydro_percent = _rms_percent(hydro, sim)
    _, kinematic_percent = _rms_percent(kinematic, sim)
    inertial_rms, _ = _rms_percent(inertial_only, sim)
    assert hydro_percent < 5.0
    assert kinematic_percent < 0.5
    assert inertial_rms > 20 * _rms_percent(hydro, sim)[0]
    # the DVL is evaluated but not fused: its surge agrees with the model-driven estimate
    dvl = hydro.innovations["dvl"]
    monitored = dvl.status == 3
    assert np.count_nonzero(monitored) > 1000
    assert float(np.sqrt(np.nanmean(dvl.innovation[monitored] ** 2))) < 0.06


def test_rts_smoother_improves_velocity_and_attitude() -> None:
    from smoother.ekf.attitude import rotvec_error_b

    sim = lake_transect()
    for kind, dvl in ((FilterKind.KINEMATIC, True), (FilterKind.HYDRODYNAMIC, True)):
        filtered = run_ekf(sim.sensor_data, sim.config, _extended(kind, dvl=dvl))
        smoothed = run_ekf(sim.sensor_data, sim.config, _extended(kind, dvl=dvl, smooth=True))
        truth = sim.truth.at(filtered.t_ns)

        def rms(x: np.ndarray) -> float:
            return float(np.sqrt(np.mean(np.sum(x**2, axis=1))))

        assert rms(smoothed.v_n - truth.v_n) < 0.8 * rms(filtered.v_n - truth.v_n)
        err_f = rotvec_error_b(filtered.q_nb_wxyz, truth.q_nb_wxyz)
        err_s = rotvec_error_b(smoothed.q_nb_wxyz, truth.q_nb_wxyz)
        assert rms(err_s) < rms(err_f)
