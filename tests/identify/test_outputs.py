"""The configuration files of ``hydronav calibrate``: comments above their keys, and the
magnetometer-only configuration with its one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from smoother.config.loader import config_to_toml_dict
from smoother.config.magnetometer import load_magnetometer_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.errors import ConfigError
from smoother.identify.output import format_value
from smoother.identify.toml_text import commented_toml
from smoother.simulate.mission import default_config

MAG_ONLY = """
[sensors.magnetometer]
rate_hz = 50.0
noise = { sigma = 50.0, unit = "nT" }
field_n = { value = [15661.0, 1103.0, 47978.0], unit = "nT" }

[topics.magnetometer]
topic = "/imu/mag"
"""


def test_comments_go_above_their_keys_in_every_table_entry() -> None:
    document = config_to_toml_dict(default_config())
    text = commented_toml(
        document,
        header=["top line"],
        comments={
            ("vehicle", "mass"): ["the mass"],
            ("vehicle.thrusters", "time_constant"): ["each lag"],
        },
    )
    lines = text.splitlines()
    assert lines[0] == "# top line"
    assert lines[lines.index("mass = 73.0") - 1] == "# the mass"
    assert text.count("# each lag\ntime_constant = ") == 5
    assert tomllib.loads(text) == document


def test_values_show_two_digits_of_their_sigma() -> None:
    assert format_value(40.7191, 1.006) == "40.7 +- 1.0"
    assert format_value(-0.272949, 0.00132) == "-0.2729 +- 0.0013"
    assert format_value(3.3e-7, 3.4e-6) == "3.3e-07 +- 3.4e-06"
    assert format_value(2.5, float("nan")) == "2.5"


def test_a_magnetometer_only_configuration(tmp_path: Path) -> None:
    path = tmp_path / "mag.toml"
    path.write_text(MAG_ONLY, encoding="utf-8")
    loaded = load_magnetometer_config(path)
    assert loaded.complete is None and loaded.imu is None
    assert loaded.mag.rate_hz == 50.0 and loaded.topics["magnetometer"].topic == "/imu/mag"
    path.write_text(MAG_ONLY.split("[topics", maxsplit=1)[0], encoding="utf-8")
    with pytest.raises(ConfigError, match=r"topics: missing: give \[topics.magnetometer\]"):
        load_magnetometer_config(path)
    path.write_text('[topics.magnetometer]\ntopic = "/imu/mag"\n[sensors]\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"sensors\.magnetometer"):
        load_magnetometer_config(path)


def test_a_whole_configuration_needs_the_magnetometer_topic() -> None:
    with pytest.raises(ConfigError, match=r"needs \[sensors.magnetometer\] and \[topics"):
        load_magnetometer_config(packaged_vehicle_path("falcon"))  # it has no [topics]
