"""gtsam's indeterminate-system errors become EstimationErrors naming what is unobservable."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from factors.keys import KeyframeKeys
from smoother.errors import EstimationError
from smoother.graph.diagnose import solver_error


def _indeterminate_error() -> RuntimeError:
    keys_0, keys_1 = KeyframeKeys.at(0), KeyframeKeys.at(1)
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.BetweenFactorPoint3(
            keys_0.velocity, keys_1.velocity, np.zeros(3), gtsam.noiseModel.Isotropic.Sigma(3, 1.0)
        )
    )
    values = gtsam.Values()
    values.insert(keys_0.velocity, np.zeros(3))
    values.insert(keys_1.velocity, np.zeros(3))
    with pytest.raises(RuntimeError) as caught:
        graph.linearize(values).optimize()
    return caught.value


def test_indeterminate_velocity_is_explained_with_its_keyframe_time():
    keyframes = np.array([0, 250_000_000], dtype=np.int64)
    error = solver_error(_indeterminate_error(), keyframes, "mission.bag")
    assert isinstance(error, EstimationError)
    message = str(error)
    assert message.startswith("mission.bag: the velocity at keyframe ")
    assert "s from the start" in message and "DVL or the thruster inputs" in message
    assert "\n" not in message


def test_other_solver_failures_keep_their_first_line():
    error = solver_error(RuntimeError("\nsomething else broke\nmore"), np.zeros(1, np.int64), "b")
    assert str(error) == "b: the graph optimisation failed: something else broke"
