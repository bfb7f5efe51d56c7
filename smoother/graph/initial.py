"""Initial state of the first keyframe and the priors that anchor the graph.

Attitude (coarse alignment over the first ``alignment_window_s``):

- roll and pitch from the mean specific force rotated into the body,
  ``f_b = R_b_imu mean(f_imu)``, assuming the mean acceleration is small
  compared with gravity (``f_b = -R_bn g_n``)::

      roll = atan2(-f_b_y, -f_b_z),   pitch = atan2(f_b_x, sqrt(f_b_y^2 + f_b_z^2))

- yaw from the mean magnetometer field (iron-corrected, rotated into the body
  with ``R_b_mag``) levelled with that roll and pitch, measured against the
  local field's own horizontal direction (:func:`factors.heading.field_declination`)::

      m_h = Ry(pitch) Rx(roll) m_b,   yaw = declination - atan2(m_h_y, m_h_x)

  Without a magnetometer yaw is the AHRS's heading (:meth:`InitialState.with_yaw`),
  and without either it is set to 0: the trajectory is then in a frame whose north
  is the vehicle's initial heading (documented fallback).

Velocity: from the first usable DVL report within the alignment window
(``v_b = R_b_dvl v_dvl - omega_b x t_b_dvl``, ``v_n = R_nb v_b``), else zero.

Position: the origin of the horizontal NED frame is the first pose; the down
coordinate is the depth of the body origin, ``z = depth - (R_nb t_b_depth)_z``
from the first depth sample, or 0 without a depth sensor.

Priors (built by :meth:`smoother.graph.builder.GraphBuilder.prior_factors`; all at
keyframe 0 except the globals; documented in docs/smoother.md):

- pose: rotation sigmas ``(roll_pitch, roll_pitch, yaw)`` rad and isotropic
  position sigma ``initial_position_sigma`` m, in the Pose3 tangent space
  (body-frame rotation vector, body-frame position offset); without a heading
  source the yaw sigma is the roll/pitch sigma (the frame is defined by it);
- velocity: the DVL sigma (m/s, at least the DVL floor) when a DVL report
  gave it, else ``initial_velocity_sigma``;
- IMU bias: zero mean, the configured turn-on sigmas (accelerometer m/s^2,
  gyro rad/s);
- water current: zero mean, ``current_prior_sigma`` horizontal
  (``current_sigma_without_dvl`` with no DVL report) and
  ``current_vertical_sigma`` vertical (:func:`factors.current.current_prior_factor`);
- model scales: the configured ``(drag_scale, thrust_scale)`` per axis with
  ``model_scale_prior_sigma``; DVL scale factor: zero with
  ``dvl_scale_prior_sigma``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from factors.heading import field_declination
from smoother.config.model import Config
from smoother.graph.options import SmootherOptions
from smoother.rotations import R_to_rpy, rpy_to_R
from smoother.streams import DepthSamples, DvlSamples, ImuSamples, MagSamples

FloatArray = NDArray[np.float64]

_NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class InitialState:
    """The first keyframe's state and where each part came from.

    ``R_nb`` body to NED; ``p_n`` m; ``v_n`` m/s; ``heading_from_mag``: yaw came
    from the magnetometer, ``heading_from_ahrs``: from an AHRS (else it is 0 by
    definition); ``velocity_from_dvl``;
    ``velocity_sigma`` (m/s) of the velocity prior.
    """

    R_nb: FloatArray
    p_n: FloatArray
    v_n: FloatArray
    heading_from_mag: bool
    velocity_from_dvl: bool
    velocity_sigma: float
    heading_from_ahrs: bool = False

    def with_yaw(self, yaw: float) -> InitialState:
        """This state turned to the heading ``yaw`` (rad) of an AHRS (roll, pitch kept; the
        velocity turned with it)."""
        roll, pitch, old = R_to_rpy(self.R_nb)
        turn = rpy_to_R(0.0, 0.0, yaw - old)
        return replace(
            self,
            R_nb=rpy_to_R(roll, pitch, yaw),
            v_n=turn @ self.v_n,
            heading_from_ahrs=True,
        )


def calibrated_field(m_mag: FloatArray, config: Config) -> FloatArray:
    """Magnetometer samples (N, 3) with the configured iron removed: ``A^-1 (m - b_hard)``."""
    spec = config.sensors.mag
    if spec is None:
        return np.asarray(m_mag, dtype=float)
    corrected = np.asarray(m_mag, dtype=float) - np.asarray(spec.hard_iron, dtype=float)
    result: FloatArray = np.linalg.solve(np.asarray(spec.soft_iron, dtype=float), corrected.T).T
    return result


def level_attitude(f_b: FloatArray) -> tuple[float, float]:
    """Roll and pitch (rad) from a body-frame specific force at rest (m/s^2)."""
    roll = math.atan2(-f_b[1], -f_b[2])
    pitch = math.atan2(f_b[0], math.hypot(f_b[1], f_b[2]))
    return roll, pitch


def magnetic_yaw(m_b: FloatArray, roll: float, pitch: float, declination: float) -> float:
    """Yaw (rad) of a body-frame field vector levelled with ``roll`` and ``pitch``."""
    m_h = rpy_to_R(roll, pitch, 0.0) @ np.asarray(m_b, dtype=float)
    return float(declination - math.atan2(m_h[1], m_h[0]))


def initial_state(
    t0_ns: int,
    imu: ImuSamples,
    *,
    mag: MagSamples | None,
    dvl: DvlSamples | None,
    dvl_rows: NDArray[np.int64],
    depth: DepthSamples | None,
    config: Config,
    options: SmootherOptions,
) -> InitialState:
    """Coarse alignment at ``t0_ns`` (see the module docstring).

    ``mag``, ``dvl`` and ``depth`` are ``None`` when not used; ``dvl_rows`` are
    the usable DVL rows.
    """
    window_end = t0_ns + round(options.alignment_window_s * _NS_PER_S)
    imu_rows = slice(
        int(np.searchsorted(imu.t_ns, t0_ns)), int(np.searchsorted(imu.t_ns, window_end)) + 1
    )
    R_b_imu = np.asarray(config.sensors.imu.mounting.R_b_s, dtype=float)
    f_b = R_b_imu @ imu.f_imu[imu_rows].mean(axis=0)
    roll, pitch = level_attitude(f_b)

    yaw = 0.0
    heading_from_mag = False
    mag_spec = config.sensors.mag
    if mag is not None and mag_spec is not None and len(mag) > 0:
        mag_rows = slice(
            int(np.searchsorted(mag.t_ns, t0_ns)), int(np.searchsorted(mag.t_ns, window_end)) + 1
        )
        field = calibrated_field(mag.m_mag[mag_rows], config)
        if field.shape[0] > 0:
            m_b = np.asarray(mag_spec.mounting.R_b_s, dtype=float) @ field.mean(axis=0)
            yaw = magnetic_yaw(m_b, roll, pitch, field_declination(mag_spec.field_n))
            heading_from_mag = True
    R_nb = rpy_to_R(roll, pitch, yaw)

    v_n = np.zeros(3)
    velocity_from_dvl = False
    velocity_sigma = options.initial_velocity_sigma
    dvl_spec = config.sensors.dvl
    if dvl is not None and dvl_spec is not None and dvl_rows.size > 0:
        first = int(dvl_rows[0])
        if int(dvl.t_ns[first]) <= window_end:
            gyro_row = max(0, int(np.searchsorted(imu.t_ns, dvl.t_ns[first], side="right")) - 1)
            omega_b = R_b_imu @ imu.omega_imu[gyro_row]
            R_b_dvl = np.asarray(dvl_spec.mounting.R_b_s, dtype=float)
            v_b = R_b_dvl @ dvl.v_dvl[first] - np.cross(omega_b, dvl_spec.mounting.t_b_s)
            v_n = R_nb @ v_b
            velocity_from_dvl = True
            velocity_sigma = max(dvl_spec.noise_sigma, options.dvl_sigma_floor)

    p_n = np.zeros(3)
    depth_spec = config.sensors.depth
    if depth is not None and depth_spec is not None and len(depth) > 0:
        row = min(int(np.searchsorted(depth.t_ns, t0_ns)), len(depth) - 1)
        p_n[2] = float(depth.depth[row]) - float((R_nb @ depth_spec.mounting.t_b_s)[2])
    return InitialState(
        R_nb=R_nb,
        p_n=p_n,
        v_n=v_n,
        heading_from_mag=heading_from_mag,
        velocity_from_dvl=velocity_from_dvl,
        velocity_sigma=velocity_sigma,
    )
