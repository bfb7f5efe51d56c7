"""Attitude and heading sources (``[topics.ahrs]``): orientations, Euler angles, headings.

Every source ends in :func:`attitude_samples`: the orientation of the source's sensor
frame ``s`` in local NED with true north, ``q_ns_wxyz``, and per-report sigmas about
the NED axes (:class:`smoother.streams.AttitudeSamples`).

- ``sensor_msgs/msg/Imu``: ``orientation`` (``q_xyzw``) with ``orientation_covariance``
  (rad^2 about the reference frame's x, y, z axes); a message whose
  ``orientation_covariance[0]`` is -1 carries no orientation (REP-145) and is dropped.
  An IMU topic's own orientation is read this way too when the configuration has no
  ``[topics.ahrs]`` (:func:`implicit_ahrs_spec`).
- ``geometry_msgs/msg/QuaternionStamped`` (``quaternion``), ``PoseStamped``
  (``pose.orientation``), ``PoseWithCovarianceStamped`` (``pose.pose.orientation``, the
  rotation block of ``pose.covariance``).
- ``dvl_msgs/msg/DVLDR`` (Water Linked's ROS 2 driver): ``roll``, ``pitch``, ``yaw`` in
  degrees, Euler ZYX (``R = Rz(yaw) Ry(pitch) Rx(roll)``) of the DVL frame in the topic's
  convention (the A50 reports in its own x-forward, y-right, z-down frame:
  ``convention = "ned-frd"``).
- ``std_msgs/msg/Float64``, ``Float32`` (``data``) and any message by ``field = "..."``:
  a heading alone, in ``unit`` (``rad`` default, ``deg``), ``direction``
  ``clockwise-from-north`` (a compass heading, the default) or
  ``counterclockwise-from-east`` (an ENU yaw).

Frames: an ``enu-flu`` orientation ``R_enu_flu`` becomes
``R_ns = R_NED_ENU R_enu_flu R_FLU_FRD``; ``ned-frd`` is taken as it is. A source whose
``north = "magnetic"`` is turned to true north with ``[origin]
magnetic_declination_deg`` (``R_ns = Rz(declination) R_ms``); without the declination
the topic fails with the key to set.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array, option_number
from smoother.bag.findings import Check, Decision, Findings
from smoother.config.model import Convention, TopicSpec
from smoother.config.units import Quantity, unit_factor
from smoother.quaternions import multiply, normalize
from smoother.roles import Role
from smoother.rotations import R_FLU_FRD, R_NED_ENU, R_to_quat_wxyz, xyzw_to_wxyz
from smoother.streams import AttitudeSamples

#: Options of an IMU topic's own orientation read as the AHRS (not written back).
IMPLICIT = "implicit"


def implicit_ahrs_spec(imu: TopicSpec) -> TopicSpec:
    """``[topics.ahrs]`` for the orientation of the IMU topic ``imu`` (quiet when it has none)."""
    options: dict[str, object] = {IMPLICIT: True}
    if "north" in imu.options:
        options["north"] = imu.options["north"]
    return TopicSpec(
        role=Role.AHRS.value,
        topic=imu.topic,
        msgtype=imu.msgtype,
        convention=imu.convention,
        time_offset_ns=imu.time_offset_ns,
        options=options | ({"stamp": imu.options["stamp"]} if "stamp" in imu.options else {}),
    )


def with_implicit_ahrs(topics: Mapping[str, TopicSpec]) -> dict[str, TopicSpec]:
    """``topics`` with the IMU topic's own orientation as the AHRS when no ``[topics.ahrs]``
    is given (read only where the messages carry one: REP-145's
    ``orientation_covariance[0] != -1``)."""
    out = dict(topics)
    imu = topics.get(Role.IMU.value)
    if imu is not None and Role.AHRS.value not in topics:
        out[Role.AHRS.value] = implicit_ahrs_spec(imu)
    return out


_Q_NED_ENU = R_to_quat_wxyz(R_NED_ENU)
_Q_FLU_FRD = R_to_quat_wxyz(R_FLU_FRD)


def euler_to_quat_wxyz(rpy: FloatArray) -> FloatArray:
    """(N, 3) roll, pitch, yaw (rad) -> (N, 4) ``q_wxyz`` of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    half = 0.5 * np.asarray(rpy, dtype=np.float64)
    zeros = np.zeros(half.shape[0])

    def about(axis: int) -> FloatArray:
        q = np.column_stack([np.cos(half[:, axis]), zeros, zeros, zeros])
        q[:, 1 + axis] = np.sin(half[:, axis])
        return q

    return multiply(multiply(about(2), about(1)), about(0))


def attitude_samples(
    adapter: Adapter,
    t_ns: Int64Array,
    q_ref_s_wxyz: FloatArray,
    variances: FloatArray | None,
    *,
    convention: Convention | None = None,
    heading_only: bool = False,
) -> AttitudeSamples:
    """The stream of orientations ``q_ref_s_wxyz`` (N, 4) in the topic's convention
    (``convention`` overrides it) and north.

    ``variances`` (N, 3): rad^2 about the reference frame's x, y, z axes (None, or
    non-positive entries: not given). ``heading_only`` marks roll and pitch as not
    measured (infinite sigmas).
    """
    spec = adapter.spec
    q = normalize(np.asarray(q_ref_s_wxyz, dtype=np.float64))
    if (convention or spec.convention) is Convention.ENU_FLU:
        q = multiply(multiply(_Q_NED_ENU, q), _Q_FLU_FRD)
        order = [1, 0, 2]  # ENU x, y, z variances -> NED north, east, down
    else:
        order = [0, 1, 2]
    if spec.options.get("north") == "magnetic":
        declination = adapter.conversion.magnetic_declination
        if declination is None:
            adapter.findings.add(
                Check.MISSING_FIELD,
                Decision.FAIL,
                f"topic {spec.topic}: [topics.{spec.role}] references magnetic north but the "
                "configuration gives no declination: set magnetic_declination_deg in [origin] "
                '(or north = "true" if the source corrects it itself)',
                role=spec.role,
                topic=spec.topic,
            )
            declination = 0.0
        q = multiply(euler_to_quat_wxyz(np.array([[0.0, 0.0, declination]]))[0], q)
    n = len(t_ns)
    sigma = np.full((n, 3), np.nan)
    if variances is not None:
        v = np.asarray(variances, dtype=np.float64)[:, order]
        with np.errstate(invalid="ignore"):
            sigma = np.where(np.isfinite(v) & (v > 0.0), np.sqrt(np.abs(v)), np.nan)
    if heading_only:
        sigma[:, :2] = np.inf
    q = np.where(q[:, :1] < 0.0, -q, q)
    return AttitudeSamples(t_ns=t_ns, q_ns_wxyz=q, sigma_rad=sigma)


def check_attitude(samples: AttitudeSamples, findings: Findings, *, topic: str) -> AttitudeSamples:
    """Reports with a finite quaternion (others dropped, reported)."""
    ok = np.all(np.isfinite(samples.q_ns_wxyz), axis=1)
    bad = int((~ok).sum())
    if bad:
        findings.add(
            Check.NON_FINITE,
            Decision.DROP,
            f"topic {topic}: {bad} attitude reports are not finite rotations: dropped",
            role=Role.AHRS.value,
            topic=topic,
            count=bad,
            t_ns=int(samples.t_ns[~ok][0]),
        )
    return AttitudeSamples(
        t_ns=samples.t_ns[ok], q_ns_wxyz=samples.q_ns_wxyz[ok], sigma_rad=samples.sigma_rad[ok]
    )


class _QuaternionAdapter(Adapter):
    """Shared part of the sources that give ``q_xyzw`` in four columns, then variances."""

    role = Role.AHRS

    def convert(self, t_ns: Int64Array, values: FloatArray) -> AttitudeSamples:
        """The orientation of columns 0-3 with the variances of the columns after them."""
        variances = values[:, 4:7] if values.shape[1] >= 7 else None
        return attitude_samples(self, t_ns, xyzw_to_wxyz(values[:, 0:4]), variances)


class ImuOrientationAdapter(_QuaternionAdapter):
    """sensor_msgs/Imu ``orientation`` -> :class:`AttitudeSamples`; messages whose
    ``orientation_covariance[0]`` is -1 (no orientation) are dropped."""

    msgtypes = ("sensor_msgs/msg/Imu",)
    paths = (
        "orientation.x",
        "orientation.y",
        "orientation.z",
        "orientation.w",
        "orientation_covariance[0]",
        "orientation_covariance[4]",
        "orientation_covariance[8]",
    )

    def convert(self, t_ns: Int64Array, values: FloatArray) -> AttitudeSamples:
        """Orientations of the messages that carry one."""
        provided = values[:, 4] != -1.0
        missing = int((~provided).sum())
        if missing and not self.spec.options.get(IMPLICIT):
            self.findings.add(
                Check.MISSING_FIELD,
                Decision.FAIL if missing == len(provided) else Decision.DROP,
                f"topic {self.spec.topic}: {missing} of {len(provided)} messages carry no "
                "orientation (orientation_covariance[0] = -1)"
                + (": choose an AHRS topic that has one" if missing == len(provided) else ""),
                role=self.role.value,
                topic=self.spec.topic,
                count=missing,
            )
        return super().convert(t_ns[provided], values[provided])


class QuaternionStampedAdapter(_QuaternionAdapter):
    """geometry_msgs/QuaternionStamped -> :class:`AttitudeSamples` (no covariance)."""

    msgtypes = ("geometry_msgs/msg/QuaternionStamped",)
    paths = ("quaternion.x", "quaternion.y", "quaternion.z", "quaternion.w")


class PoseStampedOrientationAdapter(_QuaternionAdapter):
    """geometry_msgs/PoseStamped orientation -> :class:`AttitudeSamples` (no covariance)."""

    msgtypes = ("geometry_msgs/msg/PoseStamped",)
    paths = ("pose.orientation.x", "pose.orientation.y", "pose.orientation.z", "pose.orientation.w")


class PoseWithCovarianceOrientationAdapter(_QuaternionAdapter):
    """geometry_msgs/PoseWithCovarianceStamped orientation and its rotation variances."""

    msgtypes = ("geometry_msgs/msg/PoseWithCovarianceStamped",)
    paths = (
        "pose.pose.orientation.x",
        "pose.pose.orientation.y",
        "pose.pose.orientation.z",
        "pose.pose.orientation.w",
        "pose.covariance[21]",
        "pose.covariance[28]",
        "pose.covariance[35]",
    )


class DvlDrAttitudeAdapter(Adapter):
    """dvl_msgs/DVLDR ``roll``, ``pitch``, ``yaw`` (deg) -> :class:`AttitudeSamples`."""

    role = Role.AHRS
    msgtypes = ("dvl_msgs/msg/DVLDR",)
    paths = ("roll", "pitch", "yaw")

    def convert(self, t_ns: Int64Array, values: FloatArray) -> AttitudeSamples:
        """``Rz(yaw) Ry(pitch) Rx(roll)`` of the DVL frame, in the topic's convention."""
        rpy = np.radians(values[:, 0:3])
        return attitude_samples(self, t_ns, euler_to_quat_wxyz(rpy), None)


def heading_samples(adapter: Adapter, t_ns: Int64Array, heading: FloatArray) -> AttitudeSamples:
    """A heading-only stream from heading values in the topic's ``unit`` and ``direction``.

    The yaw of the sensor frame in NED is the compass heading itself
    (``clockwise-from-north``) or ``pi/2 - yaw_enu`` (``counterclockwise-from-east``); the
    topic's ``convention`` does not apply to a heading value.
    """
    spec = adapter.spec
    unit = str(spec.options.get("unit", "rad"))
    factor = unit_factor(Quantity.ANGLE, unit) or 1.0
    value = np.asarray(heading, dtype=np.float64) * factor * option_number(spec, "scale", 1.0)
    if spec.options.get("direction") == "counterclockwise-from-east":
        value = 0.5 * math.pi - value
    yaw = np.column_stack([np.zeros_like(value), np.zeros_like(value), value])
    return attitude_samples(
        adapter,
        t_ns,
        euler_to_quat_wxyz(yaw),
        None,
        convention=Convention.NED_FRD,
        heading_only=True,
    )


class HeadingAdapter(Adapter):
    """std_msgs/Float64 or Float32 ``data``: a heading (:func:`heading_samples`)."""

    role = Role.AHRS
    msgtypes = ("std_msgs/msg/Float64", "std_msgs/msg/Float32")
    paths = ("data",)

    def convert(self, t_ns: Int64Array, values: FloatArray) -> AttitudeSamples:
        """Heading-only samples."""
        return heading_samples(self, t_ns, values[:, 0])
