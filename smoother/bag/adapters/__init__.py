"""Message adapters, one module per message family, and the registry that picks one.

:func:`adapter_class` maps a role and message type to its adapter; a topic that
reads its values by field path (``field = "..."``, ``fields = [...]``) uses its
role's field-path adapter whatever its type (a depth topic
:class:`DepthValueAdapter`, the others :data:`FIELD_PATH_ADAPTERS`). The adapters
read exactly the types :data:`smoother.roles.MESSAGE_TYPES` lists per role.
"""

from __future__ import annotations

from smoother.bag.adapters.base import Adapter, Conversion
from smoother.bag.adapters.depth import DepthValueAdapter, FluidPressureAdapter
from smoother.bag.adapters.dvl_msgs import DvlMsgsAdapter
from smoother.bag.adapters.field_path import (
    FIELD_PATH_ADAPTERS,
    FinArrayAdapter,
    uses_field_paths,
)
from smoother.bag.adapters.float_stamped import FloatStampedAdapter
from smoother.bag.adapters.imu import ImuAdapter
from smoother.bag.adapters.magnetic import MagneticFieldAdapter
from smoother.bag.adapters.marine_acoustic import MarineAcousticDvlAdapter
from smoother.bag.adapters.orientation import (
    DvlDrAttitudeAdapter,
    HeadingAdapter,
    ImuOrientationAdapter,
    PoseStampedOrientationAdapter,
    PoseWithCovarianceOrientationAdapter,
    QuaternionStampedAdapter,
)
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
    DvlMsgsAdapter,
    FluidPressureAdapter,
    DepthValueAdapter,
    Float64MultiArrayAdapter,
    FloatStampedAdapter,
    RcOutAdapter,
    ImuOrientationAdapter,
    QuaternionStampedAdapter,
    PoseStampedOrientationAdapter,
    PoseWithCovarianceOrientationAdapter,
    DvlDrAttitudeAdapter,
    HeadingAdapter,
    FinArrayAdapter,
)


def adapter_class(spec: TopicSpec, msgtype: str) -> type[Adapter] | None:
    """The adapter for ``msgtype`` in ``spec``'s role (None if there is none)."""
    if spec.role == Role.DEPTH and "field" in spec.options:
        return DepthValueAdapter
    if uses_field_paths(spec) and Role(spec.role) in FIELD_PATH_ADAPTERS:
        return FIELD_PATH_ADAPTERS[Role(spec.role)]
    return next((a for a in ADAPTERS if a.role == spec.role and msgtype in a.msgtypes), None)


__all__ = ["ADAPTERS", "Adapter", "Conversion", "adapter_class"]
