"""Smoother options are validated with one-line ConfigErrors naming the option."""

from __future__ import annotations

import pytest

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
    calibration = {"surge_model": {"drag_scale": 1.1, "thrust_scale": 0.9}}
    options = with_model_calibration(SmootherOptions(), calibration)
    assert options.surge_model_scales == (1.1, 0.9)
    assert options.sway_model_scales == (1.0, 1.0)
    with pytest.raises(ConfigError, match="sway_model needs numeric"):
        with_model_calibration(SmootherOptions(), {"sway_model": {"drag_scale": 1.0}})
    with pytest.raises(ConfigError, match="surge_model_scales must be"):
        SmootherOptions(surge_model_scales=(1.0, -1.0))
