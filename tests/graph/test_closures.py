"""The closure rounds' held calibrations (smoother.graph.closures.held_factors)."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.keys import DVL_BORESIGHT_KEY, DVL_SCALE_KEY, X
from smoother.graph.closures import CALIBRATION_KEYS, held_factors


def _values() -> gtsam.Values:
    values = gtsam.Values()
    values.insert(DVL_SCALE_KEY, np.array([-0.0021]))
    values.insert(DVL_BORESIGHT_KEY, gtsam.Rot3.Ypr(0.002, -0.001, 0.0015))
    return values


def test_held_variables_are_pinned_where_they_are() -> None:
    values = _values()
    graph = held_factors(values, CALIBRATION_KEYS)
    assert graph.size() == 2  # the AHRS heading bias is not in the graph: nothing to hold
    assert graph.error(values) == pytest.approx(0.0, abs=1e-20)
    moved = gtsam.Values(values)
    moved.update(DVL_SCALE_KEY, np.array([-0.0021 + 1e-4]))  # 0.01 % of scale
    moved.update(
        DVL_BORESIGHT_KEY, values.atRot3(DVL_BORESIGHT_KEY).retract(np.array([0, 0, 1e-4]))
    )
    # a hundredth of a per cent of scale and 0.006 deg of yaw are 100 sigmas each: held
    assert graph.error(moved) == pytest.approx(0.5 * 2 * 100.0**2, rel=1e-6)


def test_only_vectors_and_rotations_are_held() -> None:
    values = _values()
    values.insert(X(0), gtsam.Pose3())
    with pytest.raises(ValueError, match="cannot hold"):
        held_factors(values, [X(0)])
