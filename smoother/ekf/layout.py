"""State layouts: where each quantity sits in a filter's state vector.

Both EKFs carry the same physical quantities, in the paper's orders:

- kinematic (eq. 26): ``[p_n, v_b, a_b, q_nb_wxyz, omega_b]`` (16),
- hydrodynamic (eq. 24, ``x = [eta, nu]`` plus the accelerations the accelerometer
  model needs): ``[p_n, q_nb_wxyz, v_b, omega_b, a_b, alpha_b]`` (19),

and in ``extended`` mode both append ``[b_g_imu, b_a_imu]`` (gyro bias, rad/s, and
accelerometer bias, m/s^2, in the IMU frame): 22 and 25 states. Units: m, m/s,
m/s^2, unit quaternion, rad/s, rad/s^2. ``v_b`` is the velocity over ground of the
body origin in the body frame (FRD), ``a_b = R_bn a_n`` the inertial acceleration
of the body origin in the body frame (so ``v_b_dot = a_b - omega_b x v_b``, eq. 27b),
``alpha_b = omega_b_dot`` the angular acceleration. The accelerometer sits off the
body origin, so it also measures ``alpha_b x t_b_imu``: the hydrodynamic model
predicts ``alpha_b`` and carries it; the kinematic model has no such prediction and,
as the paper, leaves that term in the measurement noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

BLOCK_SIZES: dict[str, int] = {
    "p_n": 3,
    "v_b": 3,
    "a_b": 3,
    "q_nb_wxyz": 4,
    "omega_b": 3,
    "alpha_b": 3,
    "b_g_imu": 3,
    "b_a_imu": 3,
}


@dataclass(frozen=True)
class StateLayout:
    """Slices of each block in the state vector; biases are ``None`` without them."""

    blocks: tuple[str, ...]
    n: int
    p: slice
    v: slice
    a: slice
    q: slice
    omega: slice
    alpha: slice | None
    b_g: slice | None
    b_a: slice | None

    @classmethod
    def from_blocks(cls, blocks: Sequence[str]) -> StateLayout:
        """Build a layout from block names in state order (see :data:`BLOCK_SIZES`)."""
        slices: dict[str, slice] = {}
        start = 0
        for name in blocks:
            size = BLOCK_SIZES[name]
            slices[name] = slice(start, start + size)
            start += size
        return cls(
            blocks=tuple(blocks),
            n=start,
            p=slices["p_n"],
            v=slices["v_b"],
            a=slices["a_b"],
            q=slices["q_nb_wxyz"],
            omega=slices["omega_b"],
            alpha=slices.get("alpha_b"),
            b_g=slices.get("b_g_imu"),
            b_a=slices.get("b_a_imu"),
        )

    @property
    def extended(self) -> bool:
        """Whether the layout carries the IMU bias states."""
        return self.b_g is not None

    def labels(self) -> list[str]:
        """One label per state component, e.g. ``p_n[0]``, for messages and plots."""
        out: list[str] = []
        for name in self.blocks:
            out.extend(f"{name}[{i}]" for i in range(BLOCK_SIZES[name]))
        return out


_BIASES = ("b_g_imu", "b_a_imu")


def kinematic_layout(*, extended: bool) -> StateLayout:
    """Paper eq. 26, optionally with the IMU bias states."""
    base = ("p_n", "v_b", "a_b", "q_nb_wxyz", "omega_b")
    return StateLayout.from_blocks(base + (_BIASES if extended else ()))


def hydrodynamic_layout(*, extended: bool) -> StateLayout:
    """Paper eq. 24 state ``[eta, nu]`` plus ``a_b, alpha_b``, optionally with the IMU biases."""
    base = ("p_n", "q_nb_wxyz", "v_b", "omega_b", "a_b", "alpha_b")
    return StateLayout.from_blocks(base + (_BIASES if extended else ()))
