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
- ``R(0)``: DVL boresight ``Rot3`` ``B`` (nominal identity): the DVL's real frame
  ``d'`` is the configured one ``d`` rotated by ``B``, ``R_b_d' = R_b_d B``.
- ``H(0)``: heading bias of an AHRS as a 1-vector (rad, nominal 0): the source's
  heading is the true one plus it (:mod:`factors.attitude`).
- ``E(j)``: the magnetometer's heading error at knot ``j`` as a 1-vector (rad; knots
  evenly spaced in time, :func:`factors.heading.heading_factor` interpolates between
  two), estimated only in the terrain loop closure rounds.
- ``M(axis)``: hydrodynamic model scales of one axis (``M(0)`` surge, ``M(1)``
  sway, ``M(2)`` heave) as a 2-vector ``[drag_scale, thrust_scale]``
  (dimensionless, nominal 1).

Tangent spaces (what a marginal covariance refers to): ``Pose3`` is
``[delta_theta_b (rad), delta_p_b (m)]`` with ``R_nb Exp(delta_theta_b)`` and
``p_n + R_nb delta_p_b``; ``Rot3`` is ``B Exp(delta_theta)`` (rad);
``ConstantBias`` is ``[accel (m/s^2), gyro (rad/s)]``; vectors are additive.

A key's symbol letter gives its variable's type (:func:`variable_kind`), tangent
dimension (:func:`variable_dimension`) and keyframe (:func:`keyframe_index`);
:func:`copy_value` copies a variable between ``gtsam.Values`` by that type.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import gtsam
from gtsam.symbol_shorthand import B, C, E, H, M, R, S, V, X

__all__ = [
    "AHRS_HEADING_BIAS_KEY",
    "DVL_BORESIGHT_KEY",
    "DVL_SCALE_KEY",
    "B",
    "C",
    "E",
    "H",
    "KeyframeKeys",
    "M",
    "R",
    "S",
    "V",
    "VariableKind",
    "X",
    "copy_value",
    "keyframe_index",
    "model_scales_key",
    "variable_dimension",
    "variable_kind",
]


class VariableKind(Enum):
    """The GTSAM type of a variable (how ``gtsam.Values`` stores it)."""

    POSE = "Pose3"
    ROTATION = "Rot3"
    POINT = "Point3"
    BIAS = "imuBias.ConstantBias"
    VECTOR = "Vector"


#: Symbol letter -> (type, tangent dimension, per keyframe), the tables above.
_VARIABLES: dict[str, tuple[VariableKind, int, bool]] = {
    "x": (VariableKind.POSE, 6, True),
    "v": (VariableKind.POINT, 3, True),
    "b": (VariableKind.BIAS, 6, True),
    "c": (VariableKind.POINT, 3, True),
    "s": (VariableKind.VECTOR, 1, False),
    "m": (VariableKind.VECTOR, 2, False),
    "r": (VariableKind.ROTATION, 3, False),
    "h": (VariableKind.VECTOR, 1, False),
    "e": (VariableKind.VECTOR, 1, False),
}


def _variable(key: int) -> tuple[VariableKind, int, bool]:
    letter = chr(gtsam.Symbol(key).chr())
    try:
        return _VARIABLES[letter]
    except KeyError:
        raise ValueError(
            f"key {gtsam.DefaultKeyFormatter(key)} is not a navigation-graph variable "
            f"(symbols {', '.join(sorted(_VARIABLES))})"
        ) from None


def variable_kind(key: int) -> VariableKind:
    """The type of the variable at ``key``, from its symbol letter."""
    return _variable(key)[0]


def variable_dimension(key: int) -> int:
    """Tangent-space dimension of the variable at ``key`` (6, 3, 6, 3, 1, 2, 3, 1, 1 for
    X V B C S M R H E)."""
    return _variable(key)[1]


def keyframe_index(key: int) -> int | None:
    """The keyframe of a per-keyframe variable (``X V B C``), None for a mission-wide one."""
    return int(gtsam.Symbol(key).index()) if _variable(key)[2] else None


def copy_value(source: gtsam.Values, target: gtsam.Values, key: int) -> None:
    """Insert the value of ``key`` in ``source`` into ``target``, typed by :func:`variable_kind`."""
    kind = variable_kind(key)
    if kind is VariableKind.POSE:
        target.insert(key, source.atPose3(key))
    elif kind is VariableKind.ROTATION:
        target.insert(key, source.atRot3(key))
    elif kind is VariableKind.BIAS:
        target.insert(key, source.atConstantBias(key))
    elif kind is VariableKind.POINT:
        target.insert(key, source.atPoint3(key))
    else:
        target.insert(key, source.atVector(key))


#: Key of the mission-wide DVL scale factor (``Vector1``).
DVL_SCALE_KEY: int = S(0)

#: Key of the mission-wide DVL boresight rotation (``Rot3``).
DVL_BORESIGHT_KEY: int = R(0)

#: Key of the mission-wide AHRS heading bias (``Vector1``, rad).
AHRS_HEADING_BIAS_KEY: int = H(0)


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
