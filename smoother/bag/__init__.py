"""Reading bag archives: ROS 1 bags, ROS 2 folders (sqlite3 or mcap), split missions.

:func:`read_mission` turns bags and a configuration into validated
:class:`~smoother.streams.SensorData`; :func:`inspect_bags` describes bags for
``hydronav inspect``. docs/ingestion.md has the ``[topics]`` schema, the
adapters and every validation decision. The names below are imported on first
use, so that ``hydronav --help`` does not load rosbags.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from smoother.bag.findings import Decision, Finding, TopicStats, ValidationReport
    from smoother.bag.inspect import InspectionResult, inspect_bags
    from smoother.bag.mission import Mission, read_mission

_EXPORTS = {
    "Decision": "smoother.bag.findings",
    "Finding": "smoother.bag.findings",
    "TopicStats": "smoother.bag.findings",
    "ValidationReport": "smoother.bag.findings",
    "InspectionResult": "smoother.bag.inspect",
    "inspect_bags": "smoother.bag.inspect",
    "Mission": "smoother.bag.mission",
    "read_mission": "smoother.bag.mission",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'smoother.bag' has no attribute {name!r}")
    return getattr(import_module(module), name)


__all__ = [
    "Decision",
    "Finding",
    "InspectionResult",
    "Mission",
    "TopicStats",
    "ValidationReport",
    "inspect_bags",
    "read_mission",
]
