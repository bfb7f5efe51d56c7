"""The estimator-independent facts of a run's ``summary.json``.

Every estimator's folder (reconstruct, compare, batch) carries, besides the
estimator's own facts (``Estimate.summary``): ``duration_s`` (s), ``distance_m``
(horizontal path length, m), ``dvl_availability`` (fraction of 1 s bins of the
mission with at least one valid DVL report outside the ``--dvl-outage`` windows;
0.0 when a configured DVL gave none, ``None`` without a DVL),
``mean_current_m_s`` (magnitude of the mean horizontal water current, m/s; ``None``
for estimators without one), ``final_position_sigma_m`` (horizontal 1-sigma at
the end, m), ``final_position_sigma_n_m`` (per NED axis, m), ``outputs`` (rows of
the trajectory), and with a geodetic ``[origin]`` in the configuration ``origin``
and ``final_position_geodetic``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smoother.config.model import Config
from smoother.estimate import Estimate, EstimatorOptions
from smoother.geodetic import ned_to_geodetic
from smoother.streams import SensorData


def dvl_availability(
    data: SensorData, config: Config, outages_s: Sequence[tuple[float, float]] = ()
) -> float | None:
    """Fraction of the mission's 1 s bins holding at least one valid DVL report outside the
    simulated outages ``outages_s`` ((start, end) s from the mission start).

    0.0 when the configuration has a DVL but no valid report arrived (an empty
    topic included); ``None`` only when there is no DVL (no DVL topic or sensor
    in the configuration and no DVL stream).
    """
    configured = config.sensors.dvl is not None or "dvl" in config.topics
    if data.dvl is None:
        return 0.0 if configured else None
    start, end = data.t_start_ns, data.t_end_ns
    bins = max(1, int(np.ceil((end - start) * 1e-9)))
    valid_t = data.dvl.t_ns[data.dvl.valid & ~data.dvl.in_outages(start, outages_s)]
    covered = np.unique(np.minimum((valid_t - start) // 1_000_000_000, bins - 1))
    return float(covered.shape[0] / bins)


def mean_current_m_s(estimate: Estimate) -> float | None:
    """Magnitude of the mean horizontal water current, m/s: ``|mean_k c_n[k, :2]|`` over the
    output stamps (the net drift the vehicle met); ``None`` when the estimator has no current."""
    if estimate.c_n is None or not len(estimate):
        return None
    return float(np.hypot(*np.mean(estimate.c_n[:, :2], axis=0)))


def mission_summary(
    estimate: Estimate, data: SensorData, config: Config, options: EstimatorOptions
) -> dict[str, Any]:
    """The estimator-independent part of ``summary.json`` (module docstring)."""
    final_sigma_n = estimate.sigma_p_n[-1] if len(estimate) else np.full(3, np.nan)
    return {
        "duration_s": estimate.duration_s,
        "distance_m": estimate.distance_travelled_m(),
        "dvl_availability": dvl_availability(data, config, options.dvl_outages_s),
        "mean_current_m_s": mean_current_m_s(estimate),
        "final_position_sigma_m": estimate.final_horizontal_sigma_m() if len(estimate) else None,
        "final_position_sigma_n_m": final_sigma_n.tolist(),
        "outputs": len(estimate),
        **geodetic_summary(estimate, config),
    }


def geodetic_summary(estimate: Estimate, config: Config) -> dict[str, Any]:
    """``origin`` and ``final_position_geodetic`` ([latitude deg, longitude deg, height m])
    when the configuration has a geodetic ``[origin]``; nothing otherwise."""
    if config.origin is None:
        return {}
    final = ned_to_geodetic(estimate.p_n[-1:], config.origin)[0] if len(estimate) else None
    return {
        "origin": {
            "latitude_deg": config.origin.latitude_deg,
            "longitude_deg": config.origin.longitude_deg,
            "surface_height_m": config.origin.height_m,
        },
        "final_position_geodetic": None if final is None else final.tolist(),
    }
