"""The simulated seabed: depth and gradient, the beams' echoes, bottom lock, scenario records."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smoother.config.model import DvlSpec, Mounting
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.scenarios import SURVEY_TERRAIN, get_scenario
from smoother.simulate.seabed import (
    DVL_ALTITUDE_RANGE,
    MAX_INCIDENCE_DEG,
    Mound,
    Seabed,
    beam_echoes,
)

A50 = DvlSpec(rate_hz=8.0, mounting=Mounting(), noise_sigma=0.01)


def _echo(seabed: Seabed, p_n: list[float], beams: np.ndarray, noise: float = 0.0):
    n_beams = beams.shape[0]
    return beam_echoes(
        seabed,
        np.array([p_n], dtype=float),
        beams[None, :, :],
        range_noise=np.full((1, n_beams), noise),
        weak=np.zeros((1, n_beams), dtype=bool),
    )


def test_gradient_matches_central_differences() -> None:
    rng = np.random.default_rng(3)
    north, east = rng.uniform(-10, 70, 200), rng.uniform(-10, 70, 200)
    _, d_n, d_e = SURVEY_TERRAIN.depth_and_gradient(north, east)
    h = 1e-5
    fd_n = (SURVEY_TERRAIN.depth_at(north + h, east) - SURVEY_TERRAIN.depth_at(north - h, east)) / (
        2 * h
    )
    fd_e = (SURVEY_TERRAIN.depth_at(north, east + h) - SURVEY_TERRAIN.depth_at(north, east - h)) / (
        2 * h
    )
    np.testing.assert_allclose(d_n, fd_n, atol=1e-7)
    np.testing.assert_allclose(d_e, fd_e, atol=1e-7)


def test_flat_seabed_gives_the_slant_range_of_each_beam() -> None:
    beams = A50.beam_unit_dvl()
    echoes = _echo(Seabed(depth=20.0), [3.0, -4.0, 12.0], beams, noise=0.002)
    assert echoes.altitude[0] == pytest.approx(8.0)
    np.testing.assert_allclose(echoes.ranges[0], 8.0 / math.cos(A50.beam_tilt) + 0.002)
    assert echoes.locked[0]


def test_echoes_meet_a_mound_on_its_surface() -> None:
    seabed = Seabed(depth=20.0, mounds=(Mound(north=2.0, east=2.0, height=1.5, radius=2.0),))
    beams = A50.beam_unit_dvl()
    p_n = np.array([0.0, 0.0, 12.0])
    echoes = _echo(seabed, list(p_n), beams)
    hits = p_n + echoes.ranges[0][:, None] * beams
    np.testing.assert_allclose(hits[:, 2], seabed.depth_at(hits[:, 0], hits[:, 1]), atol=1e-6)
    assert echoes.ranges[0, 3] < echoes.ranges[0, 1]  # the forward-starboard beam sees the mound


def test_no_echo_beyond_range_or_at_steep_incidence() -> None:
    beams = A50.beam_unit_dvl()
    deep = _echo(Seabed(depth=DVL_ALTITUDE_RANGE[1] + 20.0), [0.0, 0.0, 5.0], beams)
    assert np.all(np.isnan(deep.ranges)) and not deep.locked[0]
    # a 45 deg slope rising to the north: the aft beams meet it beyond the incidence limit
    steep = _echo(Seabed(depth=20.0, slope_n=-1.0), [0.0, 0.0, 12.0], beams)
    incidence_aft = 45.0 + math.degrees(A50.beam_tilt)
    assert incidence_aft > MAX_INCIDENCE_DEG
    assert np.all(np.isnan(steep.ranges[0, :2])) and np.all(np.isfinite(steep.ranges[0, 2:]))
    assert not steep.locked[0]  # two beams cannot give a velocity


def test_lost_lock_follows_the_terrain() -> None:
    # the survey block's seabed deepens beyond the DVL's range towards the east
    seabed = Seabed(depth=50.0, slope_e=0.3)
    scenario = dataclasses.replace(get_scenario("seabed-survey"), seabed=seabed)
    sim = run_scenario(scenario, seed=2, duration_s=560.0, dvl_message=DvlMessage.A50)
    dvl = sim.sensor_data.dvl
    assert dvl is not None
    p = sim.truth.at(dvl.t_ns).p_n
    altitude = seabed.depth_at(p[:, 0], p[:, 1]) - p[:, 2]
    beyond, within = altitude > DVL_ALTITUDE_RANGE[1] + 2.0, altitude < DVL_ALTITUDE_RANGE[1] - 2.0
    assert beyond.sum() > 100 and within.sum() > 100
    assert not dvl.valid[beyond].any()
    assert np.all(np.isnan(dvl.beam_ranges[beyond]))
    assert dvl.valid[within].mean() > 0.85


def test_seabed_record_round_trip() -> None:
    record = SURVEY_TERRAIN.to_json()
    assert len(record["mounds"]) == 40 and len(record["sand_waves"]) == 2
    again = Seabed.from_json(record)
    rng = np.random.default_rng(1)
    north, east = rng.uniform(-10, 70, 50), rng.uniform(-10, 70, 50)
    np.testing.assert_allclose(again.depth_at(north, east), SURVEY_TERRAIN.depth_at(north, east))
