"""Mission simulator: a closed-loop 6-DOF truth and the ROS recording it would make.

In memory (for tests and experiments)::

    from smoother.simulate import run_scenario
    sim = run_scenario("lake-transect", seed=1)
    sim.truth.at(sim.sensor_data.dvl.t_ns)   # truth at the DVL instants
    sim.sensor_data                          # what ingestion reads from the bag

On disk: :func:`write_mission` (``hydronav simulate``) writes the bag, the
truth (``truth.tum``, ``truth.csv``), ``config.toml`` and ``scenario.json``.
See docs/simulator.md.

The names below load on first use, so that ``hydronav --help`` stays fast.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from smoother.simulate.mission import ImuBiasTruth, Simulation, run_scenario
    from smoother.simulate.options import BagFormat, DvlMessage, Quirks
    from smoother.simulate.recording import MissionSummary, write_mission
    from smoother.simulate.scenarios import SCENARIOS, Scenario, get_scenario
    from smoother.simulate.truth import Truth

_EXPORTS = {
    "SCENARIOS": "scenarios",
    "BagFormat": "options",
    "DvlMessage": "options",
    "Quirks": "options",
    "ImuBiasTruth": "mission",
    "MissionSummary": "recording",
    "Scenario": "scenarios",
    "Simulation": "mission",
    "Truth": "truth",
    "get_scenario": "scenarios",
    "run_scenario": "mission",
    "write_mission": "recording",
}

__all__ = [
    "SCENARIOS",
    "BagFormat",
    "DvlMessage",
    "ImuBiasTruth",
    "MissionSummary",
    "Quirks",
    "Scenario",
    "Simulation",
    "Truth",
    "get_scenario",
    "run_scenario",
    "write_mission",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'smoother.simulate' has no attribute {name!r}")
    return getattr(import_module(f"smoother.simulate.{module}"), name)
