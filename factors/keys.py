"""Variables of the navigation graph and their keys.

Per keyframe ``i``:

========  =========================  ==================================================
key       type                       meaning
========  =========================  ==================================================
``X(i)``  ``gtsam.Pose3``            ``(R_nb, p_n)``: body to NED rotation and the body
                                     origin's NED position (m).
``V(i)``  ``Point3`` (3-vector)      ``v_n``: NED velocity of the body origin over
                                     ground (m/s).
``B(i)``  ``imuBias.ConstantBias``   accelerometer (m/s^2) and gyro (rad/s) biases in
                                     the IMU frame, as GTSAM defines them (subtracted
                                     from the raw IMU measurement).
``C(i)``  ``Point3`` (3-vector)      ``c_n``: water current, NED velocity of the water
                                     over ground (m/s).
========  =========================  ==================================================

Mission-wide (optional) variables:

- ``S(0)``: DVL scale factor ``s`` as a 1-vector (dimensionless, nominal 0): the
  DVL reports ``(1 + s)`` times the true velocity.
- ``M(axis)``: hydrodynamic model scales of one axis (``M(0)`` surge, ``M(1)``
  sway, ``M(2)`` heave) as a 2-vector ``[drag_scale, thrust_scale]``
  (dimensionless, nominal 1).

Tangent spaces (what a marginal covariance refers to): ``Pose3`` is
``[delta_theta_b (rad), delta_p_b (m)]`` with ``R_nb Exp(delta_theta_b)`` and
``p_n + R_nb delta_p_b``; ``ConstantBias`` is ``[accel (m/s^2), gyro (rad/s)]``;
vectors are additive.
"""

from __future__ import annotations

from dataclasses import dataclass

from gtsam.symbol_shorthand import B, C, M, S, V, X

__all__ = [
    "DVL_SCALE_KEY",
    "B",
    "C",
    "KeyframeKeys",
    "M",
    "S",
    "V",
    "X",
    "model_scales_key",
]

#: Key of the mission-wide DVL scale factor (``Vector1``).
DVL_SCALE_KEY: int = S(0)


def model_scales_key(axis: int) -> int:
    """Key of the ``[drag_scale, thrust_scale]`` 2-vector of body axis ``axis`` (0, 1, 2)."""
    if axis not in (0, 1, 2):
        raise ValueError(f"model axis must be 0 (surge), 1 (sway) or 2 (heave), got {axis}")
    return M(axis)


@dataclass(frozen=True)
class KeyframeKeys:
    """The keys of one keyframe's variables (pose, velocity, IMU bias, water current).

    Factor builders take these instead of loose integers so the key of each role
    is named; :meth:`at` gives the standard ``X(i), V(i), B(i), C(i)`` layout.
    """

    pose: int
    velocity: int
    bias: int
    current: int

    @classmethod
    def at(cls, i: int) -> KeyframeKeys:
        """Standard keys of keyframe ``i``."""
        return cls(pose=X(i), velocity=V(i), bias=B(i), current=C(i))
