"""uuv_gazebo_ros_plugins_msgs/FloatStamped: one topic per thruster (``thrusters/<id>/input``).

Each topic gives one column (``data * input_scale``); :func:`merge_zero_order_hold`
joins the columns into one :class:`ThrusterInputs` at the union of their stamps,
each thruster holding its last input, starting once every thruster has reported.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array
from smoother.bag.adapters.thrusters import input_scale
from smoother.roles import Role
from smoother.streams import ThrusterInputs


class FloatStampedAdapter(Adapter):
    """uuv_gazebo_ros_plugins_msgs/FloatStamped -> a one-thruster :class:`ThrusterInputs`."""

    role = Role.THRUSTERS
    msgtypes = ("uuv_gazebo_ros_plugins_msgs/msg/FloatStamped",)
    paths = ("data",)

    def convert(self, t_ns: Int64Array, values: FloatArray) -> ThrusterInputs:
        """One column: ``data * input_scale``."""
        return ThrusterInputs(t_ns=t_ns, u=values[:, 0:1] * input_scale(self.spec))


def merge_zero_order_hold(columns: Sequence[ThrusterInputs]) -> tuple[ThrusterInputs, int]:
    """Join per-thruster streams (sorted, unique stamps) into one; also return rows skipped.

    Row ``k`` holds, for every thruster, its last input at or before ``t[k]``;
    stamps before the last thruster's first input are skipped (their count is
    returned) because the input of some thruster is unknown there.
    """
    if any(len(c) == 0 for c in columns):
        empty = ThrusterInputs(np.empty(0, np.int64), np.empty((0, len(columns))))
        return empty, 0
    t_all = np.unique(np.concatenate([c.t_ns for c in columns]))
    start = max(int(c.t_ns[0]) for c in columns)
    t = t_all[t_all >= start]
    u = np.empty((len(t), len(columns)))
    for j, column in enumerate(columns):
        row = np.searchsorted(column.t_ns, t, side="right") - 1
        u[:, j] = column.u[row, 0]
    return ThrusterInputs(t_ns=t, u=u), int(len(t_all) - len(t))
