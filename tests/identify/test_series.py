"""The mission series: between keyframes the velocity is carried by the accelerometer, and
it follows the true velocity closer than an interpolation of the keyframes."""

from __future__ import annotations

import numpy as np

from smoother.identify.series import mission_series

from .conftest import _truth_estimate


def test_the_velocity_between_keyframes_follows_the_accelerometer(perfect_series) -> None:
    sim, _ = perfect_series
    estimate = _truth_estimate(sim)
    series = mission_series(sim.sensor_data, sim.config, estimate, window_s=1.0)
    truth = sim.truth.at(series.t_ns).v_b
    t, t_key = series.t_ns.astype(float), estimate.t_ns.astype(float)
    linear = np.column_stack([np.interp(t, t_key, estimate.v_b[:, j]) for j in range(3)])
    carried_rms = np.sqrt(np.mean((series.v_b - truth) ** 2, axis=0))
    linear_rms = np.sqrt(np.mean((linear - truth) ** 2, axis=0))
    assert np.all(carried_rms < 0.3 * linear_rms), (carried_rms, linear_rms)
    assert np.all(carried_rms < 5e-4), carried_rms
