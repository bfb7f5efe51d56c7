"""The seabed from the DVL's beams: points, bathymetry grid, mesh and the crossover check.

- :mod:`~smoother.mapping.pose`: a trajectory's poses interpolated on SE(3);
- :mod:`~smoother.mapping.points`: beam ranges -> seabed points with sigmas;
- :mod:`~smoother.mapping.grid`: the bathymetry grid;
- :mod:`~smoother.mapping.registration`, :mod:`~smoother.mapping.crossovers`: where passes
  cross, how far their seabeds disagree in height and horizontally;
- :mod:`~smoother.mapping.files`: the PLY, mesh and GeoTIFF files (open3d, rasterio: the
  optional extra ``hydronav[3d]``);
- :mod:`~smoother.mapping.seabed_map`: one estimate's map and its summary.

docs/mapping.md describes the whole. The package imports no estimator, pipeline, report
or command line (an import-linter contract).
"""
