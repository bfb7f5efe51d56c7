"""NED <-> WGS-84 about a geodetic origin, and the config's ``[origin]`` table."""

from __future__ import annotations

import csv
import json
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from smoother.cli import main
from smoother.config import config_to_toml_dict, parse_config
from smoother.config.model import GeodeticOrigin
from smoother.config.packaged import packaged_vehicle_path
from smoother.errors import ConfigError
from smoother.estimate import read_trajectory_csv
from smoother.geodetic import (
    GEODETIC_CSV,
    WGS84_A,
    WGS84_F,
    ecef_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_ned,
    ned_to_geodetic,
)
from smoother.simulate.recording import write_mission

#: Lake Vaettern, where the paper's field test took place.
VAETTERN = GeodeticOrigin(latitude_deg=58.35, longitude_deg=14.55, height_m=110.0)


def test_ecef_of_the_equator_and_the_pole():
    x_e = geodetic_to_ecef(np.deg2rad([0.0, 90.0]), np.deg2rad([0.0, 0.0]), np.zeros(2))
    np.testing.assert_allclose(x_e[0], [WGS84_A, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(x_e[1], [0.0, 0.0, WGS84_A * (1.0 - WGS84_F)], atol=1e-6)


def test_geodetic_round_trip_everywhere_a_vehicle_can_be():
    rng = np.random.default_rng(7)
    lat = np.deg2rad(rng.uniform(-89.9, 89.9, 500))
    lon = np.deg2rad(rng.uniform(-180.0, 180.0, 500))
    height = rng.uniform(-11_000.0, 1_000.0, 500)
    lat2, lon2, height2 = ecef_to_geodetic(geodetic_to_ecef(lat, lon, height))
    np.testing.assert_allclose(lat2, lat, atol=1e-12)  # rad: 6 um on the ground
    np.testing.assert_allclose(lon2, lon, atol=1e-12)
    np.testing.assert_allclose(height2, height, atol=1e-6)


def test_one_kilometre_north_is_one_kilometre_of_meridian_arc():
    """Moving north by d changes the latitude by d / M, M the meridian radius of curvature."""
    origin = GeodeticOrigin(latitude_deg=0.0, longitude_deg=10.0)
    lla = ned_to_geodetic(np.array([[1000.0, 0.0, 0.0], [0.0, 1000.0, 0.0]]), origin)
    meridian_radius = WGS84_A * (1.0 - WGS84_F * (2.0 - WGS84_F))
    assert lla[0, 0] == pytest.approx(np.rad2deg(1000.0 / meridian_radius), rel=1e-6)
    assert lla[1, 1] - 10.0 == pytest.approx(np.rad2deg(1000.0 / WGS84_A), rel=1e-6)
    # the tangent plane leaves the curved surface: 1 km away it is d^2 / (2 R) above it
    assert lla[0, 2] == pytest.approx(1000.0**2 / (2.0 * meridian_radius), rel=1e-3)


def test_down_is_minus_height_and_the_origin_maps_to_itself():
    lla = ned_to_geodetic(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 25.0]]), VAETTERN)
    np.testing.assert_allclose(lla[0], [58.35, 14.55, 110.0], atol=1e-9)
    np.testing.assert_allclose(lla[1], [58.35, 14.55, 85.0], atol=1e-9)


def test_ned_round_trip_over_a_ten_kilometre_survey():
    rng = np.random.default_rng(3)
    p_n = rng.uniform([-10_000.0, -10_000.0, 0.0], [10_000.0, 10_000.0, 500.0], (200, 3))
    np.testing.assert_allclose(
        geodetic_to_ned(ned_to_geodetic(p_n, VAETTERN), VAETTERN), p_n, atol=1e-6
    )


def _document(origin: dict[str, Any] | None) -> dict[str, Any]:
    document = tomllib.loads(packaged_vehicle_path("falcon").read_text(encoding="utf-8"))
    if origin is not None:
        document["origin"] = origin
    return document


def test_config_origin_loads_and_round_trips():
    origin = {"latitude_deg": 58.35, "longitude_deg": 14.55, "surface_height": 110.0}
    config = parse_config(tomli_w.dumps(_document(origin)), source="mission.toml")
    assert config.origin == VAETTERN
    again = parse_config(tomli_w.dumps(config_to_toml_dict(config)), source="again.toml")
    assert again.origin == VAETTERN
    assert parse_config(tomli_w.dumps(_document(None)), source="m.toml").origin is None


@pytest.mark.parametrize(
    ("origin", "message"),
    [
        ({"latitude_deg": 91.0, "longitude_deg": 0.0}, "origin.latitude_deg: must be in [-90, 90]"),
        ({"latitude_deg": 0.0, "longitude_deg": 200.0}, "origin.longitude_deg: must be in"),
        ({"latitude_deg": 0.0}, "origin.longitude_deg: missing"),
        ({"latitude_deg": 0.0, "longitude_deg": 0.0, "height": 3.0}, "origin.height"),
    ],
)
def test_config_origin_errors_name_the_key(origin: dict[str, Any], message: str):
    with pytest.raises(ConfigError, match=None) as excinfo:
        parse_config(tomli_w.dumps(_document(origin)), source="mission.toml")
    assert message in str(excinfo.value)
    assert str(excinfo.value).startswith("mission.toml")


def test_reconstruct_writes_the_trajectory_in_wgs84(tmp_path: Path):
    folder = tmp_path / "sim"
    write_mission(folder, "lake-transect", seed=2, duration_s=12.0)
    config = folder / "config.toml"
    with_origin = tmp_path / "with-origin.toml"
    with_origin.write_text(
        config.read_text()
        + "\n[origin]\nlatitude_deg = 58.35\nlongitude_deg = 14.55\nsurface_height = 110.0\n"
    )
    out = tmp_path / "out"
    bag = next(p for p in folder.iterdir() if p.name.startswith("mission"))
    args = ["reconstruct", str(bag), "--config", str(with_origin), "--estimator", "ekf-kinematic"]
    result = CliRunner().invoke(main, [*args, "--no-report", "-q", "-o", str(out)])
    assert result.exit_code == 0, result.output
    with (out / GEODETIC_CSV).open(newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][:4] == ["t_ns", "latitude [deg]", "longitude [deg]", "height [m]"]
    lla = np.array(rows[1:], dtype=float)[:, 1:4]
    estimate = read_trajectory_csv(out / "trajectory.csv")
    np.testing.assert_array_equal([int(row[0]) for row in rows[1:]], estimate.t_ns)
    np.testing.assert_allclose(geodetic_to_ned(lla, VAETTERN), estimate.p_n, atol=1e-3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["origin"]["latitude_deg"] == 58.35
    np.testing.assert_allclose(summary["final_position_geodetic"], lla[-1], rtol=0, atol=1e-4)
    plain = tmp_path / "plain"
    result = CliRunner().invoke(main, [*args[:3], str(config), *args[4:], "-q", "-o", str(plain)])
    assert result.exit_code == 0, result.output
    assert not (plain / GEODETIC_CSV).exists()
    assert "origin" not in json.loads((plain / "summary.json").read_text())
