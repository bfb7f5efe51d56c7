"""Smoother options and calibration files are validated with one-line ConfigErrors naming
the option, or the file and the key."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest

from smoother.calibration import AxisScales, BoresightPrior, ModelCalibration, read_calibration
from smoother.errors import ConfigError
from smoother.graph.options import SmootherOptions, with_model_calibration


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"lag_s": -1.0}, "lag_s must be a positive number"),
        ({"surge_process_noise": float("nan")}, "surge_process_noise"),
        ({"keyframe_min_interval_s": 0.6}, "keyframe_min_interval_s must be below"),
        ({"lag_s": 0.5}, "must span at least two keyframe intervals"),
        ({"dvl_outages_s": ((30.0, 10.0),)}, "DVL outage 30.0:10.0 s"),
        ({"batch_max_iterations": 0}, "must be >= 1"),
    ],
)
def test_bad_options_are_refused(changes, message):
    with pytest.raises(ConfigError, match=message):
        SmootherOptions(**changes)


def test_defaults_are_valid():
    options = SmootherOptions()
    assert options.keyframe_min_interval_s < options.keyframe_max_interval_s


def test_model_scales_come_from_an_earlier_calibration():
    content = {
        "surge_model": {
            "drag_scale": 1.1,
            "thrust_scale": 0.9,
            "drag_scale_sigma": 0.02,
            "thrust_scale_sigma": 0.03,
        },
        "dvl_scale_factor": {"value": 0.001, "sigma": 0.002},
    }
    calibration = ModelCalibration.from_mapping(content, source="cal.json")
    options = with_model_calibration(SmootherOptions(), calibration)
    assert options.surge_model == AxisScales(scales=(1.1, 0.9), sigmas=(0.02, 0.03))
    assert options.sway_model == AxisScales(scales=(1.0, 1.0), sigmas=None)
    with pytest.raises(ConfigError, match=r"surge_model\.scales must be"):
        SmootherOptions(surge_model=AxisScales(scales=(1.0, -1.0), sigmas=None))
    with pytest.raises(ConfigError, match=r"sway_model\.sigmas must be"):
        SmootherOptions(sway_model=AxisScales(scales=(1.0, 1.0), sigmas=(0.0, 0.1)))


def test_sigmas_not_computed_leave_the_default_prior():
    content = {"sway_model": {"drag_scale": 1.2, "thrust_scale": 1.0, "drag_scale_sigma": None}}
    calibration = ModelCalibration.from_mapping(content, source="cal.json")
    nan = {"sway_model": {"drag_scale": 1.2, "thrust_scale": 1.0, "drag_scale_sigma": math.nan}}
    assert ModelCalibration.from_mapping(nan, source="run") == dataclasses.replace(
        calibration, source="run"
    )
    assert calibration.axes["sway"].sigmas is None
    assert with_model_calibration(SmootherOptions(), calibration).sway_model.scales == (1.2, 1.0)


def test_a_boresight_in_the_calibration_is_the_prior_of_the_smoothers():
    cov = [[4e-6, -1e-6, 0.0], [-1e-6, 3e-6, 0.0], [0.0, 0.0, 9e-6]]
    entry = {"rpy_deg": [0.1, -0.2, 2.0], "covariance_rad2": cov, "sigma_deg": [9, 9, 9]}
    calibration = ModelCalibration.from_mapping({"dvl_boresight": entry}, source="cal.json")
    assert calibration.axes == {}
    prior = calibration.dvl_boresight
    rows = ((4e-6, -1e-6, 0.0), (-1e-6, 3e-6, 0.0), (0.0, 0.0, 9e-6))
    assert prior == BoresightPrior(rpy_deg=(0.1, -0.2, 2.0), cov_rad2=rows)
    options = with_model_calibration(SmootherOptions(), calibration)
    assert options.calibrate_dvl_boresight and options.dvl_boresight_prior == prior
    # only sigmas: their diagonal; not computed (null): no covariance, the configured sigma
    sigmas = {"rpy_deg": [0.0, 0.0, 1.0], "sigma_deg": [0.1, 0.2, 0.3]}
    diagonal = BoresightPrior.from_mapping(sigmas, source="cal.json").cov_rad2
    assert diagonal is not None
    assert [diagonal[k][k] for k in range(3)] == pytest.approx(
        [math.radians(s) ** 2 for s in (0.1, 0.2, 0.3)]
    )
    unknown = {"rpy_deg": [0.0, 0.0, 1.0], "sigma_deg": [None, None, None]}
    assert BoresightPrior.from_mapping(unknown, source="cal.json").cov_rad2 is None
    nan = {"rpy_deg": [0.0, 0.0, 1.0], "sigma_deg": [math.nan] * 3, "covariance_rad2": None}
    assert BoresightPrior.from_mapping(nan, source="cal.json").cov_rad2 is None


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"sway_model": {"drag_scale": 1.0}}, r"cal.json: sway_model.thrust_scale is missing"),
        ({"surge_model": {"drag_scale": "x", "thrust_scale": 1}}, r"surge_model.drag_scale must"),
        ({"surge_model": {"drag_scale": -1.0, "thrust_scale": 1}}, r"surge_model.drag_scale"),
        ({"surge_model": [1.0, 1.0]}, r"cal.json: surge_model must be a table"),
        (
            {"dvl_scale_factor": {"value": 0.0}},
            r"cal.json: no surge_model, sway_model or dvl_boresight entry",
        ),
        ({"dvl_boresight": {"sigma_deg": [1, 1, 1]}}, r"dvl_boresight.rpy_deg is missing"),
        ({"dvl_boresight": {"rpy_deg": [1, 2]}}, r"dvl_boresight.rpy_deg must be three numbers"),
        (
            {"dvl_boresight": {"rpy_deg": [0, 0, 1], "sigma_deg": [0.1, 0.0, 0.1]}},
            r"dvl_boresight.sigma_deg must be positive",
        ),
        (
            {"dvl_boresight": {"rpy_deg": [0, 0, 1], "covariance_rad2": [[1, 0, 0]] * 2}},
            r"covariance_rad2 must be three rows",
        ),
        (
            {
                "dvl_boresight": {
                    "rpy_deg": [0, 0, 1],
                    "covariance_rad2": [[1e-4, 2e-4, 0], [2e-4, 1e-4, 0], [0, 0, 1e-4]],
                }
            },
            r"covariance_rad2 must be symmetric positive definite",
        ),
    ],
)
def test_bad_calibrations_name_the_file_and_key(content, message):
    with pytest.raises(ConfigError, match=message):
        ModelCalibration.from_mapping(content, source="cal.json")


def test_calibration_files_that_cannot_be_read(tmp_path: Path):
    broken = tmp_path / "calibration.json"
    broken.write_text("{not json")
    with pytest.raises(ConfigError, match=r"calibration.json: not a JSON calibration file"):
        read_calibration(broken)
    broken.write_text("[1, 2]")
    with pytest.raises(ConfigError, match=r"holds one JSON object"):
        read_calibration(broken)
    with pytest.raises(ConfigError, match=r"cannot read the calibration"):
        read_calibration(tmp_path / "missing.json")
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"surge_model": {"drag_scale": 1.0, "thrust_scale": 1.1}}))
    assert read_calibration(good).axes["surge"].scales == (1.0, 1.1)
    assert read_calibration(good).source == str(good)


def test_calibration_sigmas_are_the_prior_with_the_dvl(lake_short):
    """A tight prior from a calibration file holds the scales; a loose one lets the DVL move
    them."""
    from smoother.graph.run import run_isam2

    def surge(sigma: float) -> dict[str, float]:
        content = {
            "surge_model": {
                "drag_scale": 1.3,
                "thrust_scale": 1.3,
                "drag_scale_sigma": sigma,
                "thrust_scale_sigma": sigma,
            }
        }
        calibration = ModelCalibration.from_mapping(content, source="cal.json")
        options = with_model_calibration(SmootherOptions(), calibration)
        result = run_isam2(lake_short.sensor_data, lake_short.config, options)
        estimated: dict[str, float] = result.calibration["surge_model"]
        return estimated

    tight = surge(1e-4)
    assert abs(tight["drag_scale"] - 1.3) < 5e-4 and abs(tight["thrust_scale"] - 1.3) < 5e-4
    assert tight["drag_scale_sigma"] <= 1e-4
    loose = surge(0.3)
    assert loose["drag_scale_sigma"] > 10 * tight["drag_scale_sigma"]
