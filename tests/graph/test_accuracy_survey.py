"""Water current and DVL loss on ten minutes of the survey (seed 5, constant 0.2 m/s current).

With the DVL the horizontal current is within 0.03 m/s RMS while the DVL reports; when the DVL
is lost for the last five minutes, the current estimated before carries the dead reckoning:
the error grows by at most 3 % of the distance travelled without it. Position NEES within
half and twice its dimension.
"""

from __future__ import annotations

import numpy as np
import pytest

from smoother.graph.options import SmootherOptions
from smoother.graph.run import SmootherResult, run_isam2
from smoother.simulate import Simulation

from .test_accuracy_lake import distance, horizontal_error, position_nees, rms

pytestmark = pytest.mark.slow

LOST_FROM_S = 300.0


@pytest.fixture(scope="module")
def with_dvl(survey_constant_current: Simulation) -> SmootherResult:
    sim = survey_constant_current
    return run_isam2(sim.sensor_data, sim.config)


def _dvl_covered(sim: Simulation, t_ns: np.ndarray) -> np.ndarray:
    """Keyframes with a valid DVL report within 1 s (outages and dropouts excluded)."""
    dvl = sim.sensor_data.dvl
    assert dvl is not None
    valid_t = dvl.t_ns[dvl.valid]
    nearest = np.clip(np.searchsorted(valid_t, t_ns), 1, len(valid_t) - 1)
    gap = np.minimum(np.abs(valid_t[nearest] - t_ns), np.abs(valid_t[nearest - 1] - t_ns))
    covered: np.ndarray = gap <= 1_000_000_000
    return covered


def test_current_is_within_3_cm_s_while_the_dvl_reports(with_dvl, survey_constant_current):
    sim = survey_constant_current
    smoothed = with_dvl.smoothed
    assert smoothed.c_n is not None
    error = smoothed.c_n[:, :2] - sim.truth.at(smoothed.t_ns).c_n[:, :2]
    covered = _dvl_covered(sim, smoothed.t_ns)
    assert covered.mean() > 0.8
    assert rms(np.linalg.norm(error[covered], axis=1)) <= 0.03


def test_position_nees_is_consistent(with_dvl, survey_constant_current):
    assert 0.5 * 3 <= position_nees(with_dvl.smoothed, survey_constant_current) <= 2.0 * 3


def test_current_carries_the_dead_reckoning_when_the_dvl_is_lost(survey_constant_current):
    sim = survey_constant_current
    options = SmootherOptions(dvl_outages_s=((LOST_FROM_S, 1.0e6),), compute_marginals=False)
    smoothed = run_isam2(sim.sensor_data, sim.config, options).smoothed
    t_s = (smoothed.t_ns - smoothed.t_ns[0]) * 1e-9
    lost = t_s >= LOST_FROM_S
    error = horizontal_error(smoothed, sim)
    growth = error[lost].max() - error[np.searchsorted(t_s, LOST_FROM_S)]
    assert growth <= 0.03 * distance(sim, smoothed.t_ns[lost])
