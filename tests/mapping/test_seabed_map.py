"""The seabed map of a simulated survey: points against the simulated seabed, the grid, the
crossover offsets against the true navigation errors, flat seabed, the mesh, the files."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

from smoother.config.model import Mounting
from smoother.errors import MapError
from smoother.estimate import Estimate
from smoother.mapping.files import MESH_PLY, POINTS_ENU_PLY, POINTS_PLY, write_grid
from smoother.mapping.points import beam_geometry, beam_mounting, seabed_points
from smoother.mapping.registration import DETERMINED, NOT_DETERMINED
from smoother.mapping.seabed_map import build_map, write_map
from smoother.rotations import R_to_rpy, rpy_to_R
from smoother.simulate.mission import Simulation
from smoother.simulate.scenarios import SURVEY_TERRAIN
from tests.mapping.conftest import drifting_estimate, metre_drift


def test_points_lie_on_the_simulated_seabed(survey) -> None:
    estimate = drifting_estimate(survey, lambda t: np.zeros((t.size, 3)))
    seabed = build_map(estimate, survey.sensor_data, survey.config)
    p = seabed.points.p_n
    error = p[:, 2] - SURVEY_TERRAIN.depth_at(p[:, 0], p[:, 1])
    # range noise 1 cm, DVL misalignment and scale error: centimetres
    assert float(np.sqrt(np.mean(error**2))) < 0.03
    assert seabed.geometry == "configuration"
    assert np.all(seabed.points.sigma_h >= 0.28) and np.all(seabed.points.sigma_v >= 0.01)
    grid = seabed.grid
    filled = grid.count > 0
    assert grid.filled > 500
    assert np.all(np.isfinite(grid.mean[filled])) and np.all(np.isnan(grid.mean[~filled]))
    assert int(grid.count.sum()) == len(seabed.points)


def _with_boresight(estimate: Estimate, B: np.ndarray) -> Estimate:
    """``estimate`` as the smoother with ``calibrate_dvl_boresight`` reports ``B``."""
    rpy_deg = np.degrees(R_to_rpy(B)).tolist()
    return dataclasses.replace(
        estimate, summary={"calibration": {"dvl_boresight": {"rpy_deg": rpy_deg}}}
    )


def _depth_rms(sim: Simulation, estimate: Estimate) -> tuple[float, str]:
    """The points' depth error against the simulated seabed (RMS, m), and the mounting's
    source."""
    spec = sim.config.sensors.dvl
    dvl = sim.sensor_data.dvl
    assert spec is not None and dvl is not None
    mounting = beam_mounting(estimate, spec)
    p = seabed_points(estimate, dvl, spec, beam_geometry(dvl, spec), mounting).p_n
    error = p[:, 2] - SURVEY_TERRAIN.depth_at(p[:, 0], p[:, 1])
    return float(np.sqrt(np.mean(error**2))), mounting.source


def test_the_estimated_boresight_turns_the_beams(survey) -> None:
    """A boresight ``B`` places the beams as the mounting ``R_b_dvl B`` configured would;
    the true one (the simulator's 0.1 deg misalignment) brings the points closer to the
    seabed, a wrong one moves them off."""
    spec = survey.config.sensors.dvl
    assert spec is not None
    estimate = drifting_estimate(survey, lambda t: np.zeros((t.size, 3)))
    B = rpy_to_R(*np.radians([1.0, -2.0, 3.0]))
    turned = beam_mounting(_with_boresight(estimate, B), spec)
    configured = Mounting(spec.mounting.R_b_s @ B, spec.mounting.t_b_s)
    as_configured = beam_mounting(estimate, dataclasses.replace(spec, mounting=configured))
    np.testing.assert_allclose(turned.R_b_dvl, as_configured.R_b_dvl, atol=1e-12)
    assert as_configured.source == "configuration"

    R_true = rpy_to_R(*np.radians(survey.info["dvl"]["true_mounting_rpy_deg"]))
    B_true = spec.mounting.R_b_s.T @ R_true
    rms_configured, _ = _depth_rms(survey, estimate)
    rms_true, source = _depth_rms(survey, _with_boresight(estimate, B_true))
    rms_wrong, _ = _depth_rms(survey, _with_boresight(estimate, B))
    assert source == "configuration and the estimated boresight"
    assert rms_true < 0.95 * rms_configured  # 0.0093 against 0.0110 m
    assert rms_wrong > 3.0 * rms_true


def test_crossover_offsets_equal_the_difference_of_navigation_errors(survey) -> None:
    estimate = drifting_estimate(survey, metre_drift)
    seabed = build_map(estimate, survey.sensor_data, survey.config)
    assert len(seabed.crossings) >= 3
    t0 = int(estimate.t_ns[0])
    checked = 0
    for crossing in seabed.crossings:
        drift_a = metre_drift(np.array([(crossing.pass_a.t_closest_ns - t0) * 1e-9]))[0, :2]
        drift_b = metre_drift(np.array([(crossing.pass_b.t_closest_ns - t0) * 1e-9]))[0, :2]
        truth = drift_b - drift_a
        assert np.linalg.norm(truth) > 0.25  # decimetres to metres of drift between the passes
        if crossing.registration.status == DETERMINED:
            error = float(np.linalg.norm(crossing.registration.offset_n - truth))
            assert error < 0.1 + 0.3 * float(np.linalg.norm(truth))
            checked += 1
        # the height check sees the drift on the sloping terrain
        assert crossing.height.cells > 0
    assert checked >= 2


def test_flat_seabed_leaves_the_offset_undetermined(flat_survey) -> None:
    estimate = drifting_estimate(flat_survey, metre_drift)
    seabed = build_map(estimate, flat_survey.sensor_data, flat_survey.config)
    assert seabed.crossings
    for crossing in seabed.crossings:
        assert crossing.registration.status == NOT_DETERMINED
        assert not math.isfinite(crossing.registration.sigma_major_m)
        assert abs(crossing.height.median_m) < 0.05  # flat: the passes agree in depth


def test_files_and_the_mesh_against_the_seabed(survey, tmp_path) -> None:
    import open3d as o3d

    estimate = drifting_estimate(survey, lambda t: np.zeros((t.size, 3)))
    seabed = build_map(estimate, survey.sensor_data, survey.config)
    entry = write_map(tmp_path, seabed, survey.config)
    assert entry["files"] == [POINTS_PLY, POINTS_ENU_PLY, MESH_PLY, "bathymetry.npz"]
    cloud = o3d.t.io.read_point_cloud(tmp_path / POINTS_PLY)
    np.testing.assert_allclose(cloud.point.positions.numpy(), seabed.points.p_n)
    np.testing.assert_allclose(cloud.point["depth"].numpy()[:, 0], seabed.points.p_n[:, 2])
    mesh = o3d.io.read_triangle_mesh(tmp_path / MESH_PLY)
    vertices = np.asarray(mesh.vertices)
    assert len(vertices) == entry["mesh"]["vertices"] > 1000
    low, high = seabed.points.p_n.min(axis=0), seabed.points.p_n.max(axis=0)
    assert np.all(vertices[:, 0] >= low[1] - 1e-6) and np.all(vertices[:, 0] <= high[1] + 1e-6)
    assert np.all(vertices[:, 1] >= low[0] - 1e-6) and np.all(vertices[:, 1] <= high[0] + 1e-6)
    # the surface follows the simulated seabed (ENU: z = -depth) where the beams saw it
    depth = -vertices[:, 2]
    truth = SURVEY_TERRAIN.depth_at(vertices[:, 1], vertices[:, 0])
    assert float(np.median(np.abs(depth - truth))) < 0.1
    data = np.load(tmp_path / "bathymetry.npz")
    np.testing.assert_array_equal(data["count"], seabed.grid.count)
    assert float(data["cell_m"]) == seabed.grid.spec.cell_m


def test_geotiff_with_an_origin(survey, tmp_path) -> None:
    import rasterio

    from smoother.config.model import GeodeticOrigin

    estimate = drifting_estimate(survey, lambda t: np.zeros((t.size, 3)))
    grid = build_map(estimate, survey.sensor_data, survey.config).grid
    name = write_grid(tmp_path, grid, GeodeticOrigin(58.35, 14.55, 110.0))
    with rasterio.open(tmp_path / name) as dataset:
        assert dataset.count == 4 and dataset.crs is not None
        depth = dataset.read(1)
        np.testing.assert_array_equal(depth[::-1, :], grid.mean)
        transform = dataset.transform
        assert transform.c == grid.spec.east0  # west edge
        assert transform.f == grid.spec.north0 + grid.spec.shape[0] * grid.spec.cell_m


def test_without_the_extra_the_map_fails_in_one_line(survey, tmp_path, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "open3d", None)  # import open3d raises ImportError
    estimate = drifting_estimate(survey, lambda t: np.zeros((t.size, 3)))
    seabed = build_map(estimate, survey.sensor_data, survey.config)
    with pytest.raises(MapError, match=r"hydronav\[3d\]") as info:
        write_map(tmp_path, seabed, survey.config)
    assert "\n" not in str(info.value)
