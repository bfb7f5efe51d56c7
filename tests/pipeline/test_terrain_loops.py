"""Terrain loop closures (smoother.pipeline.terrain_loops) on short simulated surveys: the
closures remove drift, no closure along a direction the terrain does not fix, and wrong
registrations are rejected by the robust kernel."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoother.estimate import Estimate, EstimatorOptions
from smoother.graph.closures import HeadingErrorModel
from smoother.mapping.registration import DETERMINED
from smoother.pipeline import terrain_loops
from smoother.pipeline.terrain_loops import TerrainLoopRun, smooth_with_terrain_loops
from smoother.simulate.mission import Simulation
from tests.pipeline.conftest import SAND_WAVE_DIRECTION_DEG
from tests.pipeline.wrong_registrations import inject_wrong_registrations, is_wrong


def _errors(estimate: Estimate, sim: Simulation) -> tuple[float, float]:
    """RMS and final horizontal error (m) against the truth."""
    truth = sim.truth.at(estimate.t_ns).p_n
    error = np.linalg.norm(estimate.p_n[:, :2] - truth[:, :2], axis=1)
    return float(np.sqrt(np.mean(error**2))), float(error[-1])


def test_closures_remove_the_drift(
    drifting_survey: Simulation, drifting_run: TerrainLoopRun
) -> None:
    rms_without, final_without = _errors(drifting_run.first_estimate, drifting_survey)
    rms_with, final_with = _errors(drifting_run.estimate, drifting_survey)
    assert rms_without > 0.5  # the heading drift left metres to remove
    assert rms_with < 0.5 * rms_without
    assert final_with < 0.5 * final_without
    summary = drifting_run.to_json()
    assert 2 <= summary["rounds"] <= terrain_loops.TerrainLoopOptions().max_rounds
    assert summary["accepted"] >= 4 and summary["rejected"] == 0
    assert (
        summary["crossovers_after"]["height_rms_m"] < summary["crossovers_before"]["height_rms_m"]
    )
    # the covariances are the smoother's without closures, an upper bound
    np.testing.assert_array_equal(
        drifting_run.estimate.cov_p_n, drifting_run.first_estimate.cov_p_n
    )
    assert np.isfinite(drifting_run.estimate.summary["final_horizontal_sigma_m"])
    # the DVL's scale factor, which no crossing sees, stays the first smoothing's
    assert _dvl_scale(drifting_run.estimate) == pytest.approx(
        _dvl_scale(drifting_run.first_estimate), abs=1e-5
    )


def _dvl_scale(estimate: Estimate) -> float:
    """The estimated DVL scale factor (dimensionless)."""
    return float(estimate.summary["calibration"]["dvl_scale_factor"]["value"])


def test_flat_seabed_gives_no_closure(flat_survey: Simulation) -> None:
    run = smooth_with_terrain_loops(flat_survey.sensor_data, flat_survey.config, EstimatorOptions())
    assert run.rounds == ()
    np.testing.assert_array_equal(run.estimate.p_n, run.first_estimate.p_n)


def test_one_direction_sand_waves_close_across_the_crests_only(
    sand_wave_survey: Simulation,
) -> None:
    run = smooth_with_terrain_loops(
        sand_wave_survey.sensor_data, sand_wave_survey.config, EstimatorOptions()
    )
    across = np.array(
        [
            math.cos(math.radians(SAND_WAVE_DIRECTION_DEG)),
            math.sin(math.radians(SAND_WAVE_DIRECTION_DEG)),
            0.0,
        ]
    )
    closures = [c for r in run.rounds for c in r.closures]
    assert all(c.status != DETERMINED for c in closures)
    for closure in closures:
        (row,) = closure.closure.directions
        assert abs(row @ across) > 0.97  # along the waves' variation, never along the crests
    rms_without, _ = _errors(run.first_estimate, sand_wave_survey)
    rms_with, _ = _errors(run.estimate, sand_wave_survey)
    assert rms_with <= 1.05 * rms_without


def test_wrong_registrations_are_rejected(
    drifting_survey: Simulation, drifting_run: TerrainLoopRun
) -> None:
    """About one closure in ten (the same crossings in every round) offset by 5 m: the
    robust kernel rejects exactly those, and the result is about that of the survey
    without those crossings and far below the drift. The short survey has six or seven
    closures, so one is a sixth of them, and which crossings each round's map finds
    depends on the round before (a wrong closure rejected in round 1 leaves a different
    map): the two runs take different paths, 0.33 against 0.29 m, hence 20 %. The
    issue's 10 % against the clean run is measured on the 2 h survey with a hundred
    closures (docs/results.md)."""
    with inject_wrong_registrations():
        run = smooth_with_terrain_loops(
            drifting_survey.sensor_data, drifting_survey.config, EstimatorOptions()
        )
    last = run.rounds[-1]
    made_wrong = np.array([is_wrong(c.pair) for c in last.closures])
    assert made_wrong.any()
    assert not np.any(last.accepted[made_wrong])
    assert np.all(last.accepted[~made_wrong])
    with inject_wrong_registrations(push_m=None):
        without_them = smooth_with_terrain_loops(
            drifting_survey.sensor_data, drifting_survey.config, EstimatorOptions()
        )
    rms_reference, _ = _errors(without_them.estimate, drifting_survey)
    rms_without, _ = _errors(drifting_run.first_estimate, drifting_survey)
    rms, _ = _errors(run.estimate, drifting_survey)
    assert rms <= 1.2 * rms_reference  # no worse than without them, but for the rounds' paths
    assert rms < 0.6 * rms_without


def test_later_rounds_take_the_walk_the_knots_show() -> None:
    """The heading error's random walk of round 2 on: that of the knots just estimated,
    clamped between a tenth of the configured walk and the configured walk."""
    loops = terrain_loops.TerrainLoopOptions()
    configured = math.radians(loops.heading_walk_deg_per_sqrt_h) / 60.0
    model = HeadingErrorModel(
        knot_s=loops.heading_knot_s, walk_rad_per_sqrt_s=configured, first_sigma_rad=1e-3
    )
    rng = np.random.default_rng(7)
    walk = 0.3 * configured
    knots = np.cumsum(rng.normal(0.0, walk * math.sqrt(model.knot_s), 400))
    estimated = terrain_loops.estimated_heading_walk(model, knots, loops).walk_rad_per_sqrt_s
    assert estimated == pytest.approx(walk, rel=0.1)
    still = terrain_loops.estimated_heading_walk(model, np.zeros(60), loops)
    assert still.walk_rad_per_sqrt_s == pytest.approx(0.1 * configured)
    fast = terrain_loops.estimated_heading_walk(model, 100.0 * knots, loops)
    assert fast.walk_rad_per_sqrt_s == pytest.approx(configured)
