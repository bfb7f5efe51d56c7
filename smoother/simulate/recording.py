"""Write a simulated mission to a folder: the bag, the truth, the config, the scenario record.

Everything is staged in a hidden sibling folder and renamed into place only
when complete (:func:`smoother.output.atomic_output_dir`): a failed or
interrupted run leaves no output folder. Truth and messages are streamed
chunk by chunk, so memory does not grow with the mission's duration.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smoother.config.model import Config
from smoother.config.writing import config_text
from smoother.errors import ScenarioError
from smoother.output import atomic_output_dir
from smoother.simulate.bagwriter import BagSink
from smoother.simulate.messages import MessageFactory
from smoother.simulate.mission import CHUNK_STEPS, MissionRun
from smoother.simulate.options import (
    NO_QUIRKS,
    TRUTH_FILE_RATE_HZ,
    BagFormat,
    DvlMessage,
    Quirks,
)
from smoother.simulate.recording_options import Recording
from smoother.simulate.scenarios import Scenario
from smoother.simulate.truth_io import TruthWriter, scenario_json
from smoother.simulate.truth_vehicle import CoefficientOffsets


@dataclass(frozen=True)
class MissionSummary:
    """What :func:`write_mission` wrote."""

    folder: Path
    bag: Path
    message_counts: dict[str, int]
    info: dict[str, Any]


def write_mission(
    folder: Path,
    name: str | Scenario,
    *,
    seed: int,
    duration_s: float | None = None,
    bag_format: BagFormat = BagFormat.ROS2_MCAP,
    perfect_sensors: bool = False,
    mismatch: bool = True,
    config: Config | None = None,
    dvl_outages_s: Sequence[tuple[float, float]] = (),
    dvl_message: DvlMessage | None = None,
    truth_rate_hz: float = TRUTH_FILE_RATE_HZ,
    quirks: Quirks = NO_QUIRKS,
    truth_offsets: CoefficientOffsets | None = None,
    recording: Recording | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
) -> MissionSummary:
    """Simulate scenario ``name`` and write it to ``folder`` (which must not exist).

    ``folder`` receives the bag (``mission.bag`` or the ROS 2 folder
    ``mission/``), ``truth.tum``, ``truth.csv``, ``config.toml`` and
    ``scenario.json``. ``on_chunk(done, total)`` reports progress in chunks.
    Options are as for :func:`smoother.simulate.run_scenario`.
    """
    run = MissionRun(
        name,
        seed=seed,
        duration_s=duration_s,
        perfect_sensors=perfect_sensors,
        mismatch=mismatch,
        config=config,
        dvl_outages_s=dvl_outages_s,
        dvl_message=dvl_message,
        quirks=quirks,
        truth_offsets=truth_offsets,
        recording=recording,
    )
    grid_rate = 1e9 / run.timing.step_ns
    truth_every = round(grid_rate / truth_rate_hz) if truth_rate_hz > 0 else 0
    if truth_every < 1 or abs(grid_rate / truth_every - truth_rate_hz) > 1e-9 * grid_rate:
        raise ScenarioError(
            f"truth rate {truth_rate_hz:g} Hz must divide the integration rate {grid_rate:g} Hz"
        )
    factory = MessageFactory(
        run.config,
        run.dvl_message,
        ros1=bag_format.is_ros1,
        quirks=quirks,
        recording=run.recording,
    )
    total = -(-run.timing.n_steps // CHUNK_STEPS)
    with atomic_output_dir(Path(folder)) as staging:
        bag_path = staging / bag_format.bag_name()
        thruster_names = tuple(t.name for t in run.config.vehicle.thrusters)
        with (
            BagSink(bag_path, bag_format, factory) as bag,
            TruthWriter(staging, thruster_names) as truth_files,
        ):
            for done, (k0, truth, sensors) in enumerate(run.chunks(CHUNK_STEPS), start=1):
                last = done == total
                stop = len(truth) if last else len(truth) - 1
                rows = np.arange(stop, dtype=np.int64)
                truth_files.write(truth.rows(rows[(k0 + rows) % truth_every == 0]))
                bag.write(factory.serialize(sensors), until_ns=int(truth.t_ns[-1]))
                if on_chunk is not None:
                    on_chunk(done, total)
        counts = {t.topic: n for t, n in zip(factory.topics, bag.counts, strict=True)}
        info = run.info()
        info["bag_format"] = bag_format.value
        info["truth_file_rate_hz"] = grid_rate / truth_every
        comment = (
            f"navigation configuration of the simulated mission {run.scenario.name!r} "
            f"(seed {seed});\nthe truth vehicle's mismatch and the recording's quirks are in "
            "scenario.json"
        )
        text = config_text(run.config, template=run.base_config, header=comment)
        (staging / "config.toml").write_text(text, encoding="utf-8")
        (staging / "scenario.json").write_text(scenario_json(info), encoding="utf-8")
    folder = Path(folder)
    return MissionSummary(
        folder=folder, bag=folder / bag_format.bag_name(), message_counts=counts, info=info
    )
