"""The pipeline below the commands: bags -> estimator -> output folder.

- :mod:`~smoother.pipeline.registry`: the estimators by name, :func:`run_estimator`;
- :mod:`~smoother.pipeline.summary`: the estimator-independent facts of ``summary.json``;
- :mod:`~smoother.pipeline.folder`: one estimator's output folder, written the same way
  by reconstruct, compare and batch;
- :mod:`~smoother.pipeline.reconstruct`: one mission, one estimator, one folder;
- :mod:`~smoother.pipeline.runs`: several estimators on the same data (compare).

The report layer (``smoother.report``), batch (``smoother.batch``) and the command
line (``smoother.cli``) sit above it; it imports none of them.
"""
