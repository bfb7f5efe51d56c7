"""Keyframe selection from the merged sensor streams.

Keyframes are the instants at which the graph has variables (pose, velocity,
IMU bias, water current). They are placed

1. at the first IMU sample (the mission start) and the last one (its end; a
   tail shorter than ``min_interval`` after the last DVL keyframe is dropped);
2. at every usable DVL report (valid, finite, outside the configured outages),
   so that each report is fused at its own measurement time with no
   interpolation; a report closer than ``min_interval`` to the previous
   keyframe is not used (counted in :attr:`KeyframeSchedule.skipped_dvl`);
3. where no DVL report arrives for longer than ``max_interval``: the gap is
   split evenly into the fewest intervals no longer than ``max_interval``
   (DVL outages, invalid reports, or no DVL at all).

Everything else (IMU, thruster inputs, magnetometer, depth) is attached to
these instants by the graph builder. Times are int64 nanoseconds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.errors import EstimationError
from smoother.streams import DvlSamples

Int64Array = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class KeyframeSchedule:
    """Keyframe instants and the DVL report fused at each.

    ``t_ns`` (K,) strictly increasing int64 ns; ``dvl_row`` (K,) the row of the
    :class:`~smoother.streams.DvlSamples` report at keyframe ``k``, -1 if none;
    ``skipped_dvl``: usable reports left out because they followed the
    previous keyframe too closely.
    """

    t_ns: Int64Array
    dvl_row: Int64Array
    skipped_dvl: int

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def has_dvl(self) -> BoolArray:
        """Whether keyframe ``k`` carries a DVL report."""
        result: BoolArray = self.dvl_row >= 0
        return result


def usable_dvl_rows(
    dvl: DvlSamples | None,
    t_start_ns: int,
    t_end_ns: int,
    outages_s: Sequence[tuple[float, float]] = (),
) -> Int64Array:
    """Rows of the DVL reports that may be fused, in time order.

    A report is usable if it is flagged valid, its velocity is finite, it lies
    in ``[t_start_ns, t_end_ns]`` and it is not inside an outage ``(start,
    end)`` given in seconds from ``t_start_ns`` (start inclusive, end exclusive).
    """
    if dvl is None or len(dvl) == 0:
        return np.zeros(0, dtype=np.int64)
    t = dvl.t_ns
    usable = (
        np.asarray(dvl.valid, dtype=bool)
        & np.all(np.isfinite(dvl.v_dvl), axis=1)
        & (t >= t_start_ns)
        & (t <= t_end_ns)
    )
    for start_s, end_s in outages_s:
        start_ns = t_start_ns + round(start_s * _NS_PER_S)
        end_ns = t_start_ns + round(end_s * _NS_PER_S)
        usable &= ~((t >= start_ns) & (t < end_ns))
    return np.flatnonzero(usable).astype(np.int64)


def select_keyframes(
    t_start_ns: int,
    t_end_ns: int,
    dvl_t_ns: Int64Array,
    dvl_rows: Int64Array,
    *,
    max_interval_s: float,
    min_interval_s: float,
) -> KeyframeSchedule:
    """Keyframes over ``[t_start_ns, t_end_ns]`` at the DVL reports ``dvl_rows``.

    ``dvl_t_ns`` is the whole DVL stamp array; ``dvl_rows`` the usable rows
    (sorted, inside the span). See the module docstring for the rules.
    """
    if t_end_ns <= t_start_ns:
        raise EstimationError(
            "the IMU stream spans no time (one sample or none): nothing to navigate"
        )
    max_ns = round(max_interval_s * _NS_PER_S)
    min_ns = round(min_interval_s * _NS_PER_S)
    anchors_t = [t_start_ns]
    anchors_row = [-1]
    skipped = 0
    for row, t in zip(dvl_rows.tolist(), dvl_t_ns[dvl_rows].tolist(), strict=True):
        if t - anchors_t[-1] < min_ns:
            skipped += 1
            continue
        anchors_t.append(t)
        anchors_row.append(row)
    if t_end_ns - anchors_t[-1] >= min_ns:
        anchors_t.append(t_end_ns)
        anchors_row.append(-1)
    return _fill_gaps(
        np.asarray(anchors_t, dtype=np.int64),
        np.asarray(anchors_row, dtype=np.int64),
        max_ns,
        skipped,
    )


def _fill_gaps(
    anchors_t: Int64Array, anchors_row: Int64Array, max_ns: int, skipped: int
) -> KeyframeSchedule:
    """Split every anchor interval longer than ``max_ns`` evenly."""
    gaps = np.diff(anchors_t)
    pieces = np.maximum(1, -(-gaps // max_ns))  # ceil division
    total = int(pieces.sum()) + 1
    t_out = np.empty(total, dtype=np.int64)
    row_out = np.full(total, -1, dtype=np.int64)
    starts = np.concatenate([[0], np.cumsum(pieces)])
    t_out[starts] = anchors_t
    row_out[starts] = anchors_row
    for i in np.flatnonzero(pieces > 1).tolist():
        n = int(pieces[i])
        offsets = (np.arange(1, n, dtype=np.int64) * int(gaps[i])) // n
        t_out[starts[i] + 1 : starts[i] + n] = anchors_t[i] + offsets
    return KeyframeSchedule(t_ns=t_out, dvl_row=row_out, skipped_dvl=skipped)
