"""sensor_msgs/MagneticField: the magnetic field in the magnetometer frame, tesla.

``unit`` in ``[topics.magnetometer]`` rescales drivers that publish another
unit (``uT``, ``nT``, ``G``, ...); FLU topics are turned into FRD axes.
"""

from __future__ import annotations

from smoother.bag.adapters.base import Adapter, FloatArray, Int64Array, to_frd, unit_factor_of
from smoother.config.units import Quantity
from smoother.roles import Role
from smoother.streams import MagSamples


class MagneticFieldAdapter(Adapter):
    """sensor_msgs/MagneticField -> :class:`MagSamples` (T, FRD axes)."""

    role = Role.MAGNETOMETER
    msgtypes = ("sensor_msgs/msg/MagneticField",)
    paths = ("magnetic_field.x", "magnetic_field.y", "magnetic_field.z")

    def convert(self, t_ns: Int64Array, values: FloatArray) -> MagSamples:
        """Samples in tesla, FRD axes."""
        factor = unit_factor_of(self.spec, Quantity.MAGNETIC_FIELD, "T")
        return MagSamples(t_ns=t_ns, m_mag=to_frd(values[:, 0:3] * factor, self.spec.convention))
