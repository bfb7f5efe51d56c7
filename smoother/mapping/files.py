"""The map's files, written with open3d and rasterio (the optional extra ``hydronav[3d]``).

- ``seabed.ply``: the points in the nav frame (x north, y east, z down, m) with per-point
  ``time`` (s, header stamps), ``beam`` (id), ``depth`` (m), ``sigma_h`` and ``sigma_v``
  (m); ``seabed_enu.ply`` the same points in ENU, z up (x east, y north, z = -depth), as
  common point-cloud viewers expect.
- ``seabed_mesh.ply``: a surface in ENU, z up: statistical outlier removal (20
  neighbours, 2 sigma), voxel down-sampling, normals from plane fits within
  :data:`MESH_NORMAL_RADIUS_M` oriented up, screened Poisson reconstruction (depth 8);
  vertices of the lowest 5 % density, farther than :data:`MESH_MAX_GAP_M` from every
  point or outside the points' bounds are removed (surface the data does not support).
- ``bathymetry.tif`` (GeoTIFF, with an ``[origin]``): bands mean depth, standard
  deviation, count, mean per-point vertical sigma; a transverse Mercator projection
  centred on the origin (its grid north is true north there, so the local NED cells
  map onto it to millimetres over kilometres). Without an origin ``bathymetry.npz``:
  the same arrays and the grid's definition (``north0_m``, ``east0_m``, ``cell_m``;
  row ``i`` is north, column ``j`` east).

Every file is written under a temporary name and renamed into place.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from smoother.config.model import GeodeticOrigin
from smoother.errors import MapError, OutputError
from smoother.mapping.grid import BathymetryGrid
from smoother.mapping.points import SeabedPoints

POINTS_PLY = "seabed.ply"
POINTS_ENU_PLY = "seabed_enu.ply"
MESH_PLY = "seabed_mesh.ply"
GRID_TIF = "bathymetry.tif"
GRID_NPZ = "bathymetry.npz"
EXTRA = "hydronav[3d]"
#: Mesh vertices farther than this from every point (m) are removed: the surface spans a
#: pass's beam lines (4-5 m apart at 8 m altitude), not the gaps between survey lines, nor
#: the closed hull Poisson reconstruction puts around an open sheet.
MESH_MAX_GAP_M = 2.5
#: Radius of the normals' plane fits, m: wide enough to span both beam lines of a pass
#: (a single line's neighbours are collinear and leave the normal undetermined).
MESH_NORMAL_RADIUS_M = 5.0


def require(module: str) -> ModuleType:
    """Import ``open3d`` or ``rasterio``; MapError in one line naming the extra otherwise."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        if "libusb" in str(err):
            raise MapError(
                f"{module} cannot load libusb-1.0 ({err}): install the system library "
                "(Debian: apt-get install libusb-1.0-0)"
            ) from err
        raise MapError(
            f"the seabed map needs {module}, from the optional extra {EXTRA}: "
            f"pip install '{EXTRA}' (open3d-cpu and rasterio)"
        ) from err


@contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path``, renamed onto it when the block succeeds."""
    handle, name = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        os.replace(temporary, path)
    except OSError as err:
        raise OutputError(f"cannot write {path}: {err.strerror}") from err
    finally:
        temporary.unlink(missing_ok=True)


def _enu(p_n: np.ndarray) -> np.ndarray:
    """NED (M, 3) -> ENU (M, 3)."""
    return np.column_stack([p_n[:, 1], p_n[:, 0], -p_n[:, 2]])


def write_points(folder: Path, points: SeabedPoints) -> tuple[str, str]:
    """``seabed.ply`` (NED) and ``seabed_enu.ply`` (ENU) with the per-point attributes."""
    o3d = require("open3d")
    names = []
    for name, xyz in ((POINTS_PLY, points.p_n), (POINTS_ENU_PLY, _enu(points.p_n))):
        cloud = o3d.t.geometry.PointCloud(o3d.core.Tensor(np.ascontiguousarray(xyz)))
        attributes: dict[str, Any] = {
            "time": points.t_ns * 1e-9,
            "beam": points.beam.astype(np.int32),
            "depth": points.p_n[:, 2],
            "sigma_h": points.sigma_h.astype(np.float32),
            "sigma_v": points.sigma_v.astype(np.float32),
        }
        for key, values in attributes.items():
            cloud.point[key] = o3d.core.Tensor(np.ascontiguousarray(values)[:, None])
        with _atomic(Path(folder) / name) as temporary:
            if not o3d.t.io.write_point_cloud(str(temporary), cloud, write_ascii=False):
                raise OutputError(f"open3d could not write {Path(folder) / name}")
        names.append(name)
    return names[0], names[1]


@dataclass(frozen=True)
class MeshSummary:
    """The mesh written: vertices, triangles, points removed as outliers, voxel size (m)."""

    vertices: int
    triangles: int
    outliers: int
    voxel_m: float

    def to_json(self) -> dict[str, object]:
        """Plain values for summary.json."""
        return {
            "vertices": self.vertices,
            "triangles": self.triangles,
            "outliers_removed": self.outliers,
            "voxel_m": self.voxel_m,
        }


def write_mesh(folder: Path, points: SeabedPoints, voxel_m: float) -> MeshSummary:
    """``seabed_mesh.ply`` (module docstring)."""
    o3d = require("open3d")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(_enu(points.p_n)))
    kept, _ = cloud.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
    outliers = len(cloud.points) - len(kept.points)
    sampled = kept.voxel_down_sample(voxel_m)
    sampled.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=MESH_NORMAL_RADIUS_M, max_nn=200)
    )
    sampled.orient_normals_to_align_with_direction(np.array([0.0, 0.0, 1.0]))
    mesh, density = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(
        sampled, depth=8, linear_fit=True
    )
    density = np.asarray(density)
    if density.size:
        from scipy.spatial import cKDTree

        vertices = np.asarray(mesh.vertices)
        gap, _ = cKDTree(np.asarray(sampled.points)).query(vertices)
        mesh.remove_vertices_by_mask(
            (density < np.quantile(density, 0.05)) | (gap > MESH_MAX_GAP_M)
        )
    mesh = mesh.crop(sampled.get_axis_aligned_bounding_box())
    mesh.remove_unreferenced_vertices()
    mesh.compute_vertex_normals()
    path = Path(folder) / MESH_PLY
    with _atomic(path) as temporary:
        if not o3d.io.write_triangle_mesh(str(temporary), mesh):
            raise OutputError(f"open3d could not write {path}")
    return MeshSummary(
        vertices=len(mesh.vertices),
        triangles=len(mesh.triangles),
        outliers=int(outliers),
        voxel_m=voxel_m,
    )


def write_grid(folder: Path, grid: BathymetryGrid, origin: GeodeticOrigin | None) -> str:
    """``bathymetry.tif`` with an origin, else ``bathymetry.npz`` (module docstring)."""
    spec = grid.spec
    if origin is None:
        path = Path(folder) / GRID_NPZ
        with _atomic(path) as temporary, temporary.open("wb") as handle:
            np.savez_compressed(
                handle,
                mean_depth_m=grid.mean,
                std_m=grid.std,
                count=grid.count,
                sigma_v_m=grid.sigma_v,
                north0_m=spec.north0,
                east0_m=spec.east0,
                cell_m=spec.cell_m,
            )
        return GRID_NPZ
    rasterio = require("rasterio")
    from rasterio.crs import CRS
    from rasterio.transform import from_origin

    crs = CRS.from_proj4(
        f"+proj=tmerc +lat_0={origin.latitude_deg} +lon_0={origin.longitude_deg} +k=1 "
        "+x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
    )
    rows = spec.shape[0]
    north_top = spec.north0 + rows * spec.cell_m
    transform = from_origin(spec.east0, north_top, spec.cell_m, spec.cell_m)  # west, north
    bands = [grid.mean, grid.std, grid.count.astype(float), grid.sigma_v]
    descriptions = ("mean depth [m]", "std [m]", "count", "mean sigma_v [m]")
    path = Path(folder) / GRID_TIF
    with (
        _atomic(path) as temporary,
        rasterio.open(
            temporary,
            "w",
            driver="GTiff",
            height=rows,
            width=spec.shape[1],
            count=len(bands),
            dtype="float64",
            crs=crs,
            transform=transform,
            nodata=np.nan,
        ) as dataset,
    ):
        for k, (band, description) in enumerate(zip(bands, descriptions, strict=True), start=1):
            dataset.write(band[::-1, :], k)  # row 0 of a GeoTIFF is the northern edge
            dataset.set_band_description(k, description)
    return GRID_TIF
