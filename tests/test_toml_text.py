"""The TOML writer: round trips, the readable layout, and the comments of a copied config."""

from __future__ import annotations

import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smoother.config.loader import config_to_toml_dict, load_config, parse_config
from smoother.config.model import Mounting
from smoother.config.packaged import packaged_vehicle_names, packaged_vehicle_path
from smoother.config.toml_text import dumps
from smoother.config.writing import config_document, config_text
from smoother.rotations import rpy_to_R

_keys = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_-0123456789", min_size=1, max_size=8)
_scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=12),
)
_values = st.recursive(
    _scalars | st.lists(_scalars, max_size=12),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(_keys, inner, max_size=5),
    max_leaves=30,
)
_documents = st.dictionaries(_keys, _values | st.dictionaries(_keys, _values), max_size=6)


@settings(max_examples=200, deadline=None)
@given(_documents)
def test_round_trip_of_any_document(document: dict[str, Any]) -> None:
    assert tomllib.loads(dumps(document)) == document


@settings(max_examples=60, deadline=None)
@given(_documents, _documents)
def test_round_trip_through_a_template(template: dict[str, Any], document: dict[str, Any]) -> None:
    """Editing any document into any other gives exactly the other."""
    assert tomllib.loads(dumps(document, template=dumps(template))) == document


def test_round_trip_of_every_packaged_config() -> None:
    for name in packaged_vehicle_names():
        config = load_config(packaged_vehicle_path(name))
        document = config_to_toml_dict(config)
        text = dumps(document)
        assert tomllib.loads(text) == document
        again = parse_config(text, source=name)
        assert config_to_toml_dict(again) == document


def test_layout_short_arrays_on_one_line_matrices_one_row_per_line() -> None:
    config = load_config(packaged_vehicle_path("falcon"))
    lines = dumps(config_to_toml_dict(config)).splitlines()
    assert "r_b_cb = [0.0, 0.0, -0.2]" in lines
    start = lines.index("added_mass = [")
    assert lines[start + 1 : start + 8] == [
        "    [35.0, 0.0, 0.0, 0.0, 0.0, 0.0],",
        "    [0.0, 50.0, 0.0, 0.0, 0.0, 0.0],",
        "    [0.0, 0.0, 85.0, 0.0, 0.0, 0.0],",
        "    [0.0, 0.0, 0.0, 2.5, 0.0, 0.0],",
        "    [0.0, 0.0, 0.0, 0.0, 4.5, 0.0],",
        "    [0.0, 0.0, 0.0, 0.0, 0.0, 4.0],",
        "]",
    ]
    assert "[[vehicle.thrusters]]" in lines
    assert "[sensors.dvl]" in lines
    assert "mounting = { rpy_deg = [0.0, 0.0, 45.0], t_b = [-0.2, 0.0, 0.3] }" in lines
    assert max(len(line) for line in lines) <= 100


def test_template_keeps_comments_where_values_are_unchanged() -> None:
    template = (
        "# header of the template\n"
        "[vehicle]\n"
        'name = "x"   # the name\n'
        "# about the mass\n"
        "mass = 3.0   # kg\n"
        "gone = 1\n"
        "\n"
        "[sensors.dvl]\n"
        "rate_hz = 8.0   # datasheet\n"
        'noise = { sigma = 0.01, unit = "m/s" }   # about 1 %\n'
    )
    document = {
        "vehicle": {"name": "x", "mass": 4.0},
        "sensors": {"dvl": {"rate_hz": 8.0, "noise": {"sigma": 0.02, "unit": "m/s"}}},
        "topics": {"dvl": {"topic": "/dvl"}},
    }
    text = dumps(document, template=template, header="copied")
    assert tomllib.loads(text) == document
    assert text.startswith("# copied\n# header of the template\n")
    assert 'name = "x"   # the name' in text
    assert "# about the mass\nmass = 4.0\n" in text  # the old value's comment went with it
    assert "gone" not in text
    assert "rate_hz = 8.0   # datasheet" in text
    assert 'noise = { sigma = 0.02, unit = "m/s" }\n' in text
    assert text.endswith('\n\n[topics.dvl]\ntopic = "/dvl"\n')


def test_a_config_copied_from_itself_is_its_file() -> None:
    for name in packaged_vehicle_names():
        path = packaged_vehicle_path(name)
        config = load_config(path)
        assert config_text(config, template=config) == path.read_text(encoding="utf-8")


def test_a_changed_copy_keeps_the_words_of_the_unchanged_tables(tmp_path: Path) -> None:
    base = load_config(packaged_vehicle_path("falcon"))
    assert base.sensors.dvl is not None
    rotated = Mounting(rpy_to_R(0.0, 0.0, np.deg2rad(55.0)), base.sensors.dvl.mounting.t_b_s)
    changed = replace(
        base, sensors=replace(base.sensors, dvl=replace(base.sensors.dvl, mounting=rotated))
    )
    document = config_document(changed, template=base)
    assert document["vehicle"] == base.raw["vehicle"]  # diagonals, thruster defaults
    raw: dict[str, Any] = base.raw
    assert document["sensors"]["imu"] == raw["sensors"]["imu"]  # deg/s, ug units
    assert document["sensors"]["dvl"]["mounting"]["rpy_deg"] == [0.0, 0.0, 55.0]
    text = config_text(changed, template=base)
    assert "# MTi-100 datasheet" in text
    assert "# about 1 % at 1 m/s" in text
    path = tmp_path / "copy.toml"
    path.write_text(text, encoding="utf-8")
    assert config_to_toml_dict(load_config(path)) == config_to_toml_dict(changed)


@pytest.mark.parametrize("template_is_the_copy", [False, True])
def test_a_changed_copy_is_written_with_its_own_values(template_is_the_copy: bool) -> None:
    """A configuration changed after loading (its raw document is still the file's) is
    written with its own numbers, in its own units where the file's words no longer fit."""
    from smoother.simulate.mission import default_config

    base = default_config()
    imu = base.sensors.imu
    changed = replace(
        base,
        sensors=replace(
            base.sensors,
            imu=replace(imu, gyro_noise_density=10 * imu.gyro_noise_density),
        ),
    )
    text = config_text(changed, template=changed if template_is_the_copy else base)
    back = parse_config(text, source="written")
    assert back.sensors.imu.gyro_noise_density == pytest.approx(10 * imu.gyro_noise_density)
    assert back.sensors.imu.accel_noise_density == pytest.approx(imu.accel_noise_density)
