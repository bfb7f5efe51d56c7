"""The data every estimator needs before it starts: one check, shared by the EKFs and the
smoother, so that no estimator returns a "trajectory" of a few samples or tries to cross a
pause of the IMU (the process model's input) whose motion is unknown.

- the IMU stream has at least :data:`MIN_IMU_SAMPLES` samples spanning at least
  :data:`MIN_DURATION_S` seconds (one message per topic is no mission);
- no pause between two IMU samples is longer than ``max_imu_gap_s`` (default
  :data:`MAX_IMU_GAP_S`): dead reckoning across it has no measurement at all,
  and the EKF's time update would split it into many Euler steps. Such a
  mission is split at the gap by the user, not
  navigated through it.
"""

from __future__ import annotations

import numpy as np

from smoother.errors import EstimationError
from smoother.streams import SensorData

#: Fewest IMU samples a mission must have.
MIN_IMU_SAMPLES = 10
#: Shortest IMU span a mission must have, s.
MIN_DURATION_S = 0.5
#: Longest pause of the IMU an estimator crosses by default, s.
MAX_IMU_GAP_S = 1.0
_NS_PER_S = 1e9


def check_minimum_data(data: SensorData, *, max_imu_gap_s: float = MAX_IMU_GAP_S) -> None:
    """Raise :class:`EstimationError` (one line naming the source and the fix) unless ``data``
    meets the module doc's conditions."""
    t = data.imu.t_ns
    if len(t) < MIN_IMU_SAMPLES:
        raise EstimationError(
            f"{data.source}: the IMU stream has {len(t)} sample(s): at least "
            f"{MIN_IMU_SAMPLES} spanning {MIN_DURATION_S:g} s are needed to navigate"
        )
    span_s = float(t[-1] - t[0]) / _NS_PER_S
    if span_s < MIN_DURATION_S:
        raise EstimationError(
            f"{data.source}: the IMU stream spans {span_s:.3f} s: at least {MIN_DURATION_S:g} s "
            "are needed to navigate"
        )
    gaps = np.diff(t)
    worst = int(np.argmax(gaps))
    gap_s = float(gaps[worst]) / _NS_PER_S
    if gap_s > max_imu_gap_s:
        at_s = float(t[worst] - t[0]) / _NS_PER_S
        raise EstimationError(
            f"{data.source}: the IMU stream has a gap of {gap_s:.1f} s at {at_s:.1f} s from its "
            f"start (more than {max_imu_gap_s:g} s): the motion over it is unknown; "
            "split the mission at the gap and navigate each part"
        )
