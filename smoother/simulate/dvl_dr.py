"""The DVL's own dead reckoning (Water Linked's dvl_msgs/DVLDR), as the DVL computes it.

The DVL integrates its valid velocity reports with its own attitude (its internal
AHRS: the true orientation of the DVL frame with its own errors,
:class:`~smoother.simulate.ahrs.AhrsSynthesizer`, true north) from the first report:

    p_k = p_k-1 + R_nd(t_k) v_d(t_k) (t_k - t_k-1)

``R_nd`` is the reported DVL orientation; the position is of the DVL in NED from the
first report (what the driver resets to zero), ``pos_std`` grows with the distance as
1 % of it (the driver's figure of merit). Invalid reports (no bottom lock) are
carried over by the last valid velocity. Roll, pitch and yaw (deg) are the reported
orientation's ZYX angles. Everything is in the DVL's own frame conventions (NED,
x forward, y right, z down), as the A50's driver reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.quaternions import to_rotation_matrices

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: The dead reckoning's position sigma per metre travelled.
POS_STD_PER_M = 0.01


@dataclass(frozen=True)
class DeadReckoning:
    """DVLDR reports: stamps, position (m, NED), pos_std (m), roll, pitch, yaw (deg)."""

    t_ns: Int64Array
    position: FloatArray
    pos_std: FloatArray
    rpy_deg: FloatArray


class DeadReckoner:
    """Integrates DVL reports chunk by chunk (module docstring)."""

    def __init__(self) -> None:
        self._position = np.zeros(3)
        self._distance = 0.0
        self._t_ns: int | None = None
        self._velocity = np.zeros(3)

    def step(
        self, t_ns: Int64Array, v_dvl: FloatArray, valid: NDArray[np.bool_], q_nd_wxyz: FloatArray
    ) -> DeadReckoning:
        """The reports at the DVL's report instants of one chunk."""
        n = t_ns.shape[0]
        R_nd = to_rotation_matrices(q_nd_wxyz) if n else np.zeros((0, 3, 3))
        position = np.empty((n, 3))
        std = np.empty(n)
        for k in range(n):
            if valid[k]:
                self._velocity = R_nd[k] @ v_dvl[k]
            if self._t_ns is not None:
                dt = (int(t_ns[k]) - self._t_ns) * 1e-9
                self._position = self._position + self._velocity * dt
                self._distance += float(np.linalg.norm(self._velocity[:2])) * dt
            self._t_ns = int(t_ns[k])
            position[k] = self._position
            std[k] = POS_STD_PER_M * self._distance
        roll = np.degrees(np.arctan2(R_nd[:, 2, 1], R_nd[:, 2, 2]))
        pitch = np.degrees(-np.arcsin(np.clip(R_nd[:, 2, 0], -1.0, 1.0)))
        yaw = np.degrees(np.arctan2(R_nd[:, 1, 0], R_nd[:, 0, 0]))
        return DeadReckoning(
            t_ns=t_ns, position=position, pos_std=std, rpy_deg=np.column_stack([roll, pitch, yaw])
        )
