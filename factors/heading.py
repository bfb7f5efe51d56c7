"""Magnetometer factors: tilt-compensated yaw, and the 3-D field direction.

Yaw factor. The measured field ``m_mag`` (magnetometer frame, any unit) is
rotated into the body, ``m_b = R_b_mag m_mag``, and levelled with the pose's
roll and pitch (``R_nb = Rz(yaw) Ry(pitch) Rx(roll)``)::

    m_h = Ry(pitch) Rx(roll) m_b                  (horizontal "heading" frame)
    yaw_mag = declination - atan2(m_h_y, m_h_x)

``declination`` (rad, east of north positive) is the azimuth of the local field's
horizontal part, ``atan2(m_n_E, m_n_N)`` for a field model ``m_n`` (see
:func:`field_declination`); yaw is then measured against the field's own
horizontal direction. Residual (rad)::

    e = wrap(yaw_mag - yaw(R_nb)) = wrap(declination - atan2(w_y, w_x)),  w = R_nb m_b

since ``Rz(yaw)^T R_nb m_b = m_h``. ``wrap`` maps to ``[-pi, pi)``, so yaw near
+pi and a measurement near -pi give a small residual. Jacobian with the
retraction ``R_nb Exp(dtheta)`` (includes the roll/pitch dependence of the
levelling)::

    D_w_dtheta = -R_nb [m_b]x
    D_e_dtheta = [-w_y, w_x, 0] / (w_x^2 + w_y^2) R_nb [m_b]x,   D_e_dp = 0

With a slowly varying heading error of the magnetometer (a disturbance the calibration
does not remove), the residual subtracts the error ``psi(t)``, interpolated linearly
between two knots ``E(j)``, ``E(j+1)`` (1-vectors, rad) with weight ``s`` on the
later::

    e = wrap(declination - psi - atan2(w_y, w_x)),  psi = (1 - s) E(j) + s E(j+1)
    D_e_dH(j) = -(1 - s),  D_e_dE(j+1) = -s

A CustomFactor: GTSAM has no yaw-only magnetometer factor (``MagFactor*`` and
``MagPoseFactor`` predict the whole field vector, which also constrains roll
and pitch through the dip angle and the field magnitude).

Direction factor (:func:`field_direction_factor`): the built-in
``AttitudeFactorPose3`` comparing the measured field direction in the body,
``m_b / |m_b|``, with the known direction ``m_n / |m_n|`` in NED (2-D error on
the sphere, rad; sigma :func:`direction_sigma`, ``field_sigma / |m_n|``). Unlike
``MagPoseFactorPose3`` it ignores the field magnitude, which thruster currents
and soft iron disturb most.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gtsam
import numpy as np

from factors._linalg import FloatArray, as_rotation, as_vector, positive, skew
from factors.noise import RobustSpec, diagonal_noise


def wrap_angle(angle: float) -> float:
    """``angle`` (rad) wrapped to ``[-pi, pi)``."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def field_declination(field_n: FloatArray) -> float:
    """Azimuth (rad, east of north) of the horizontal part of the NED field ``field_n``."""
    field = as_vector(field_n, 3, "field_n")
    if math.hypot(field[0], field[1]) == 0.0:
        raise ValueError(f"field_n {field} has no horizontal part: heading is undefined")
    return math.atan2(field[1], field[0])


def heading_sigma(field_sigma: float, field_n: FloatArray) -> float:
    """Yaw sigma (rad) from isotropic per-axis field noise ``field_sigma`` (unit of ``field_n``).

    Small-noise propagation of the residual: ``field_sigma / |m_n horizontal|``.
    """
    field = as_vector(field_n, 3, "field_n")
    horizontal = math.hypot(field[0], field[1])
    if horizontal == 0.0:
        raise ValueError(f"field_n {field} has no horizontal part: heading is undefined")
    return positive(field_sigma, "field_sigma") / horizontal


def direction_sigma(field_sigma: float, field_n: FloatArray) -> float:
    """Direction sigma (rad, per tangent axis) from isotropic per-axis field noise.

    ``field_sigma`` in the unit of ``field_n``; small-noise propagation of the
    unit direction: ``field_sigma / |m_n|``.
    """
    norm = float(np.linalg.norm(as_vector(field_n, 3, "field_n")))
    if norm == 0.0:
        raise ValueError("field_n is zero: the field direction is undefined")
    return positive(field_sigma, "field_sigma") / norm


@dataclass(frozen=True)
class HeadingErrorKnots:
    """The two knots (keys of 1-vectors, rad) of the magnetometer's heading error around
    a sample and the weight of the later one (0-1): ``psi = (1 - s) E(j) + s E(j+1)``."""

    earlier: int
    later: int
    weight_later: float


def heading_factor(
    pose_key: int,
    field_mag: FloatArray,
    *,
    R_b_mag: FloatArray,
    declination: float,
    sigma: float,
    robust: RobustSpec | None = None,
    heading_error: HeadingErrorKnots | None = None,
) -> gtsam.CustomFactor:
    """Tilt-compensated magnetometer yaw factor on ``pose_key`` (and the knots of
    ``heading_error``, when the magnetometer's heading error is estimated).

    ``field_mag``: measured field in the magnetometer frame (calibrated for hard
    and soft iron, any unit); ``declination`` (rad); ``sigma``: yaw sigma (rad).
    """
    field_b = as_rotation(R_b_mag, "R_b_mag") @ as_vector(field_mag, 3, "field_mag")
    if not np.any(field_b):
        raise ValueError("field_mag is zero: no heading information")
    skew_field_b = skew(field_b)
    beta = float(declination)
    if not math.isfinite(beta):
        raise ValueError(f"declination must be finite, got {declination}")
    noise = diagonal_noise(np.array([positive(sigma, "heading sigma")]), robust)
    knots = heading_error
    s = 0.0 if knots is None else float(knots.weight_later)
    if not 0.0 <= s <= 1.0:
        raise ValueError(f"heading error knot weight must be within [0, 1], got {s}")

    def error(
        _: gtsam.CustomFactor, values: gtsam.Values, H: gtsam.JacobianVector | None
    ) -> FloatArray:
        R_nb = values.atPose3(pose_key).rotation().matrix()
        w = R_nb @ field_b
        psi = 0.0
        if knots is not None:
            psi = (1.0 - s) * values.atVector(knots.earlier)[0] + s * values.atVector(knots.later)[
                0
            ]
        if H is not None:
            D_az_dw = np.array([-w[1], w[0], 0.0]) / (w[0] * w[0] + w[1] * w[1])
            H[0] = np.hstack([D_az_dw @ R_nb @ skew_field_b, np.zeros(3)]).reshape(1, 6)
            if knots is not None:
                H[1] = np.array([[s - 1.0]])
                H[2] = np.array([[-s]])
        return np.array([wrap_angle(beta - psi - math.atan2(w[1], w[0]))])

    keys = [pose_key] if knots is None else [pose_key, knots.earlier, knots.later]
    return gtsam.CustomFactor(noise, keys, error)


def field_direction_factor(
    pose_key: int,
    field_mag: FloatArray,
    *,
    R_b_mag: FloatArray,
    field_n: FloatArray,
    sigma: float,
    robust: RobustSpec | None = None,
) -> gtsam.AttitudeFactorPose3:
    """Built-in ``AttitudeFactorPose3``: measured field direction in body vs ``field_n``.

    ``field_mag`` and ``field_n`` (NED) need not share a unit (only their
    directions count); ``sigma`` is the direction sigma (rad) on each of the two
    tangent axes, :func:`direction_sigma` for isotropic field noise.
    """
    reference = as_vector(field_n, 3, "field_n")
    field_b = as_rotation(R_b_mag, "R_b_mag") @ as_vector(field_mag, 3, "field_mag")
    if not (np.any(reference) and np.any(field_b)):
        raise ValueError("field_n and field_mag must be non-zero for a direction factor")
    noise = diagonal_noise(np.full(2, positive(sigma, "direction sigma")), robust)
    return gtsam.AttitudeFactorPose3(pose_key, gtsam.Unit3(reference), noise, gtsam.Unit3(field_b))
