"""The estimator registry: a name -> the :class:`~smoother.estimate.Estimator` behind it.

:data:`ESTIMATORS` maps a name to ``"module:function"``; the module is imported
only when that estimator runs, so a command starts fast and an estimator's heavy
dependencies (numba, gtsam) load only when it is used. Adding an estimator is one
line in :data:`ESTIMATORS`; :data:`DEFAULT_ESTIMATOR` names the one used without
``--estimator``.
"""

from __future__ import annotations

import importlib
from typing import cast

from smoother.config.model import Config
from smoother.errors import ConfigError
from smoother.estimate import Estimate, Estimator, EstimatorOptions
from smoother.progress import Progress
from smoother.streams import SensorData

#: name -> "module:function" of an :class:`~smoother.estimate.Estimator`.
ESTIMATORS: dict[str, str] = {
    "ekf-kinematic": "smoother.ekf.estimators:ekf_kinematic",
    "ekf-hydro": "smoother.ekf.estimators:ekf_hydro",
    "rts-kinematic": "smoother.ekf.estimators:rts_kinematic",
    "rts-hydro": "smoother.ekf.estimators:rts_hydro",
    "isam2": "smoother.graph.estimator:isam2",
}

#: The estimator ``hydronav reconstruct`` uses without ``--estimator``.
DEFAULT_ESTIMATOR = "isam2"

#: The estimators that start from ``EstimatorOptions.model_calibration`` (``--calibration``).
USES_MODEL_CALIBRATION: frozenset[str] = frozenset({"isam2"})


def get_estimator(name: str) -> Estimator:
    """The registered estimator ``name`` (its module imported now); an unknown name is a
    one-line :class:`~smoother.errors.ConfigError` listing the known ones."""
    target = ESTIMATORS.get(name)
    if target is None:
        raise ConfigError(
            f"unknown estimator {name!r}: choose one of {', '.join(sorted(ESTIMATORS))}"
        )
    module_name, _, attribute = target.partition(":")
    return cast(Estimator, getattr(importlib.import_module(module_name), attribute))


def run_estimator(
    data: SensorData,
    config: Config,
    estimator: str,
    options: EstimatorOptions,
    *,
    progress: Progress | None = None,
) -> Estimate:
    """Run the registered estimator ``estimator`` on in-memory data."""
    return get_estimator(estimator)(data, config, options, progress=progress)
