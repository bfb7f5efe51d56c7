"""Zero-order-hold windows: splitting at keyframes, tiling, and input errors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from factors.zoh import hold_window

T_NS = np.array([1_000, 2_000, 3_000, 4_000, 5_000], dtype=np.int64)


def test_window_splits_the_straddling_samples() -> None:
    window = hold_window(T_NS, 1_500, 4_250)
    assert (window.first, window.stop) == (0, 4)
    np.testing.assert_allclose(window.durations_s, [500e-9, 1000e-9, 1000e-9, 250e-9])


def test_window_on_sample_times_uses_whole_samples() -> None:
    window = hold_window(T_NS, 2_000, 4_000)
    assert (window.first, window.stop) == (1, 3)
    np.testing.assert_allclose(window.durations_s, [1000e-9, 1000e-9])


def test_last_sample_holds_until_the_window_end() -> None:
    window = hold_window(T_NS, 4_500, 7_000)
    assert (window.first, window.stop) == (3, 5)
    np.testing.assert_allclose(window.durations_s, [500e-9, 2000e-9])


def test_consecutive_windows_tile_time_exactly() -> None:
    rng = np.random.default_rng(0)
    times = np.cumsum(rng.integers(1, 10_000_000, size=500)).astype(np.int64)
    keyframes = np.unique(rng.integers(times[0], times[-1], size=20))
    held = np.zeros(times.size)
    for start, end in itertools.pairwise(keyframes):
        window = hold_window(times, int(start), int(end))
        assert window.durations_s.sum() == pytest.approx((end - start) * 1e-9, rel=1e-12)
        held[window.first : window.stop] += window.durations_s
    inside = (times >= keyframes[0]) & (times < keyframes[-1])
    interior = np.flatnonzero(inside)[:-1]
    np.testing.assert_allclose(held[interior], np.diff(times)[interior] * 1e-9, rtol=1e-12)


@pytest.mark.parametrize(
    ("times", "start", "end", "message"),
    [
        (T_NS, 500, 2_000, "no sample holds at the window start"),
        (T_NS, 3_000, 3_000, "must be after its start"),
        (T_NS.astype(np.float64), 1_000, 2_000, "integer"),
        (np.array([1_000, 3_000, 2_000, 4_000], dtype=np.int64), 1_000, 4_000, "increasing"),
        (np.array([1_000, 2_000, 2_000, 4_000], dtype=np.int64), 1_000, 4_000, "increasing"),
    ],
)
def test_bad_windows_raise(times: np.ndarray, start: int, end: int, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        hold_window(times, start, end)
