"""sensor_msgs/Imu: specific force and angular rate in the IMU frame.

``linear_acceleration`` is the specific force (a level IMU at rest reads
+g up, i.e. ``(0, 0, +9.81)`` in FLU and ``(0, 0, -9.81)`` in FRD), m/s^2;
``angular_velocity`` rad/s. Drivers that publish other units say so in
``[topics.imu]`` (``gyro_unit = "deg/s"``, ``accel_unit = "g"``, g = 9.80665
m/s^2): the values are rescaled here, once. FLU topics are turned into FRD
with ``R_FLU_FRD``.
The orientation is not used by the estimators (they compute their own); where
the driver fills it in, the gyro's unit is checked against its rotation
(:mod:`smoother.bag.gyro_unit`). A
covariance whose element 0 is -1 means the driver does not provide that
field (REP-145): such messages are dropped, and a topic that never provides
one fails.
"""

from __future__ import annotations

import numpy as np

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array, to_frd
from smoother.bag.findings import Check, Decision
from smoother.bag.gyro_unit import fit_against_orientation, report_gyro_unit
from smoother.config.topics import imu_unit, imu_unit_factor
from smoother.roles import Role
from smoother.streams import ImuSamples


class ImuAdapter(Adapter):
    """sensor_msgs/Imu -> :class:`ImuSamples` (f_imu, omega_imu in FRD axes)."""

    role = Role.IMU
    msgtypes = ("sensor_msgs/msg/Imu",)
    paths = (
        "angular_velocity.x",
        "angular_velocity.y",
        "angular_velocity.z",
        "linear_acceleration.x",
        "linear_acceleration.y",
        "linear_acceleration.z",
        "angular_velocity_covariance[0]",
        "linear_acceleration_covariance[0]",
        "orientation.x",
        "orientation.y",
        "orientation.z",
        "orientation.w",
        "orientation_covariance[0]",
    )

    def convert(self, t_ns: Int64Array, values: FloatArray) -> ImuSamples:
        """Samples in FRD axes; messages without rate or acceleration are dropped."""
        absent = np.zeros(len(t_ns), dtype=bool)
        for column, name in ((6, "angular_velocity"), (7, "linear_acceleration")):
            missing = values[:, column] == -1.0
            if np.all(missing) and missing.size:
                self.findings.add(
                    Check.MISSING_FIELD,
                    Decision.FAIL,
                    f"topic {self.spec.topic}: the IMU driver provides no {name} "
                    f"({name}_covariance[0] = -1): choose a topic that has it",
                    role=self.role.value,
                    topic=self.spec.topic,
                    count=int(missing.sum()),
                )
            elif np.any(missing):
                self.findings.add(
                    Check.MISSING_FIELD,
                    Decision.DROP,
                    f"topic {self.spec.topic}: {int(missing.sum())} messages say they carry no "
                    f"{name} ({name}_covariance[0] = -1): dropped",
                    role=self.role.value,
                    topic=self.spec.topic,
                    count=int(missing.sum()),
                    t_ns=int(t_ns[missing][0]),
                )
            absent |= missing
        keep = ~absent
        gyro = imu_unit_factor(self.spec, "gyro_unit")
        accel = imu_unit_factor(self.spec, "accel_unit")
        omega = values[keep, 0:3] * gyro
        self._check_gyro_unit(t_ns[keep], omega, values[keep, 8:13])
        return ImuSamples(
            t_ns=t_ns[keep],
            f_imu=to_frd(values[keep, 3:6] * accel, self.spec.convention),
            omega_imu=to_frd(omega, self.spec.convention),
        )

    def _check_gyro_unit(
        self, t_ns: Int64Array, omega: FloatArray, orientation: FloatArray
    ) -> None:
        """The gyro against the message orientation, where the driver provides one."""
        provided = orientation[:, 4] != -1.0
        if np.count_nonzero(provided) * 2 <= len(t_ns):
            return
        order = np.argsort(t_ns[provided], kind="stable")
        t_sorted = t_ns[provided][order]
        unique = np.concatenate([[True], np.diff(t_sorted) > 0])
        configured = imu_unit(self.spec, "gyro_unit")
        fit = fit_against_orientation(
            t_sorted[unique],
            omega[provided][order][unique],
            orientation[provided][order][unique, 0:4],
            configured,
        )
        report_gyro_unit(
            fit, configured, self.findings, topic=self.spec.topic, reference="its orientation"
        )
