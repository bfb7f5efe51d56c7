"""Keyframe selection: DVL instants, gap filling, outages, merged reports."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.errors import EstimationError
from smoother.graph.keyframes import select_keyframes, usable_dvl_rows
from smoother.streams import DvlSamples

S = 1_000_000_000


def _dvl(t_s: list[float], valid: list[bool] | None = None) -> DvlSamples:
    n = len(t_s)
    return DvlSamples(
        t_ns=np.round(np.asarray(t_s) * S).astype(np.int64),
        v_dvl=np.zeros((n, 3)),
        cov_dvl=np.full((n, 3, 3), np.nan),
        valid=np.ones(n, dtype=bool) if valid is None else np.asarray(valid),
        altitude=np.full(n, np.nan),
        beam_ranges=np.zeros((n, 0)),
    )


def test_keyframes_at_dvl_reports_and_gap_filled():
    dvl = _dvl([0.125 * i for i in range(1, 9)] + [3.0, 3.125])
    rows = usable_dvl_rows(dvl, 0, 4 * S)
    schedule = select_keyframes(0, 4 * S, dvl.t_ns, rows, max_interval_s=0.5, min_interval_s=0.04)
    t = schedule.t_ns
    assert t[0] == 0 and t[-1] == 4 * S
    assert np.all(np.diff(t) > 0)
    assert np.all(np.diff(t) <= 0.5 * S)
    # every DVL report is a keyframe, at its own stamp
    assert np.array_equal(t[schedule.dvl_row >= 0], dvl.t_ns)
    assert np.array_equal(schedule.dvl_row[schedule.dvl_row >= 0], np.arange(10))
    # the 1.0 s .. 3.0 s gap is split evenly into 4 intervals of 0.5 s
    inside = t[(t > 1 * S) & (t < 3 * S)]
    assert np.array_equal(inside, np.array([1.5, 2.0, 2.5]) * S)
    assert schedule.skipped_dvl == 0


def test_close_reports_are_skipped_and_invalid_or_outage_reports_unused():
    dvl = _dvl([0.1, 0.12, 0.5, 1.0, 1.5, 2.0], valid=[True, True, False, True, True, True])
    rows = usable_dvl_rows(dvl, 0, 3 * S, outages_s=[(1.4, 1.6)])
    assert rows.tolist() == [0, 1, 3, 5]
    schedule = select_keyframes(0, 3 * S, dvl.t_ns, rows, max_interval_s=1.0, min_interval_s=0.04)
    assert schedule.skipped_dvl == 1  # 0.12 s follows 0.1 s by 20 ms
    assert schedule.dvl_row[schedule.dvl_row >= 0].tolist() == [0, 3, 5]


def test_no_dvl_gives_regular_keyframes():
    rows = usable_dvl_rows(None, 0, 10 * S)
    schedule = select_keyframes(
        0, 10 * S + 1, np.zeros(0, np.int64), rows, max_interval_s=0.5, min_interval_s=0.04
    )
    assert len(schedule) == 22
    assert not schedule.has_dvl.any()
    assert np.diff(schedule.t_ns).max() <= 0.5 * S


def test_empty_span_is_an_estimation_error():
    with pytest.raises(EstimationError, match="spans no time"):
        select_keyframes(
            5,
            5,
            np.zeros(0, np.int64),
            np.zeros(0, np.int64),
            max_interval_s=0.5,
            min_interval_s=0.04,
        )
