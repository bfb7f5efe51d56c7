"""The cache of ``Q_D(T)`` for recurring step lengths."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.memo import NoiseCache


def test_noise_cache_keeps_recent_step_lengths_read_only() -> None:
    computed: list[float] = []

    def compute(dt: float) -> np.ndarray:
        computed.append(dt)
        return dt * np.eye(2)

    cache = NoiseCache(compute, size=2)
    first = cache(0.01)
    assert cache(0.01) is first and computed == [0.01]
    np.testing.assert_array_equal(first, 0.01 * np.eye(2))
    with pytest.raises(ValueError):
        first[0, 0] = 1.0
    cache(0.005)
    cache(0.0025)  # evicts 0.01, the oldest
    np.testing.assert_array_equal(cache(0.01), 0.01 * np.eye(2))
    assert computed == [0.01, 0.005, 0.0025, 0.01]
