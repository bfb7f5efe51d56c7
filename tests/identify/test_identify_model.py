"""The identification on a simulated mission with realistic sensors, a truth vehicle 20-40 %
off the configured one in every coefficient: the coefficients the data excite within 3 of
their sigmas of the truth, the held-out replay within 3 cm/s of the DVL, the written
configuration loads as is; and a mission at one speed warns that the damping is not
separable."""

from __future__ import annotations

from pathlib import Path

import pytest

from smoother.config.loader import config_to_toml_dict, load_config
from smoother.identify.fit import Status
from smoother.identify.output import write_identified
from smoother.identify.parameters import model_parameters
from smoother.identify.run import Identification, identify_model
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.truth_vehicle import truth_vehicle

from .conftest import OFFSETS


@pytest.fixture(scope="module")
def held_out() -> Simulation:
    """100 s of the lake transect by the same truth vehicle."""
    return run_scenario(
        "lake-transect", seed=11, truth_offsets=OFFSETS, mismatch=False, duration_s=100.0
    )


@pytest.fixture(scope="module")
def identified(identification: Simulation, held_out: Simulation) -> Identification:
    return identify_model(
        [identification.sensor_data], identification.config, held_out=[held_out.sensor_data]
    )


def test_excited_coefficients_are_within_three_sigma_of_the_truth(
    identified: Identification, identification: Simulation
) -> None:
    truth = {
        p.name: p.configured
        for p in model_parameters(truth_vehicle(identification.config.vehicle, OFFSETS))
    }
    checked = [e for e in identified.fit.estimates if e.status is Status.IDENTIFIED]
    assert len(checked) >= 15
    for e in checked:
        assert abs(e.value - truth[e.parameter.name]) < 3.0 * e.sigma, (e, truth[e.parameter.name])
    for name in ("added_mass.surge", "linear_damping.surge", "quadratic_damping.surge"):
        assert identified.fit.estimate(name).status is Status.IDENTIFIED


def test_the_held_out_replay_follows_the_dvl(identified: Identification) -> None:
    (replay,) = [r for r in identified.replays if r.held_out]
    assert replay.identified.surge_rms < 0.03
    (training,) = [r for r in identified.replays if not r.held_out]
    assert training.identified.surge_rms < 0.5 * training.configured.surge_rms


def test_the_written_configuration_loads_as_identified(
    identified: Identification, tmp_path: Path
) -> None:
    path = tmp_path / "identified.toml"
    write_identified(path, identified, config_name="falcon.toml")
    text = path.read_text(encoding="utf-8")
    assert "identified (1-sigma): surge" in text
    assert "Force reference" in text
    loaded = load_config(path)
    estimate = identified.fit.estimate("quadratic_damping.surge")
    assert loaded.vehicle.quadratic_damping[0] == pytest.approx(
        estimate.value, abs=estimate.sigma / 10
    )
    for key in ("sensors", "topics"):  # everything but the vehicle as in the input
        assert config_to_toml_dict(loaded)[key] == config_to_toml_dict(identified.config)[key]


def test_one_speed_does_not_separate_the_damping(constant_speed: Simulation) -> None:
    result = identify_model([constant_speed.sensor_data], constant_speed.config)
    surge = [e for e in result.fit.estimates if e.parameter.name.endswith("damping.surge")]
    assert all(e.status is Status.NOT_SEPARABLE for e in surge)
    assert any(
        "linear_damping.surge" in w and "quadratic_damping.surge" in w and "not separable" in w
        for w in result.fit.warnings
    ), result.fit.warnings
