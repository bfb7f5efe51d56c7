"""Message adapters, one module per message family, and the registry that picks one.

:func:`adapter_class` maps a role and message type to its adapter; a depth
topic with ``field = "..."`` uses :class:`DepthValueAdapter` whatever its type.
The adapters read exactly the types :data:`smoother.roles.MESSAGE_TYPES` lists per role.
"""

from __future__ import annotations

from smoother.bag.adapters.base import Adapter, Conversion
from smoother.bag.adapters.depth import DepthValueAdapter, FluidPressureAdapter
from smoother.bag.adapters.float_stamped import FloatStampedAdapter
from smoother.bag.adapters.imu import ImuAdapter
from smoother.bag.adapters.magnetic import MagneticFieldAdapter
from smoother.bag.adapters.marine_acoustic import MarineAcousticDvlAdapter
from smoother.bag.adapters.rcout import RcOutAdapter
from smoother.bag.adapters.thrusters import Float64MultiArrayAdapter
from smoother.bag.adapters.twist import TwistAdapter, TwistWithCovarianceAdapter
from smoother.bag.adapters.uuv_dvl import UuvDvlAdapter
from smoother.bag.adapters.waterlinked import WaterLinkedA50Adapter
from smoother.config.model import TopicSpec
from smoother.roles import Role

ADAPTERS: tuple[type[Adapter], ...] = (
    ImuAdapter,
    MagneticFieldAdapter,
    TwistWithCovarianceAdapter,
    TwistAdapter,
    WaterLinkedA50Adapter,
    UuvDvlAdapter,
    MarineAcousticDvlAdapter,
    FluidPressureAdapter,
    DepthValueAdapter,
    Float64MultiArrayAdapter,
    FloatStampedAdapter,
    RcOutAdapter,
)


def adapter_class(spec: TopicSpec, msgtype: str) -> type[Adapter] | None:
    """The adapter for ``msgtype`` in ``spec``'s role (None if there is none)."""
    if spec.role == Role.DEPTH and "field" in spec.options:
        return DepthValueAdapter
    return next((a for a in ADAPTERS if a.role == spec.role and msgtype in a.msgtypes), None)


__all__ = ["ADAPTERS", "Adapter", "Conversion", "adapter_class"]
