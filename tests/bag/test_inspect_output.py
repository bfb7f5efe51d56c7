"""What ``hydronav inspect`` prints: whole columns without a terminal, and another time base
named once instead of as a latency."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from smoother.bag.inspect import inspect_bags
from smoother.cli import main
from smoother.cli.inspect import time_difference
from tests.bag.bagkit import (
    EPOCH_NS,
    NS,
    MessageMaker,
    bag_path,
    nav_mission,
    restamped,
    stamp_of,
    write_bag,
)

FMT = "mcap"
#: Header stamps of a simulator that starts its clock at zero: the mission starts at 42 s.
SIM_START_NS = 42 * NS


def _sim_time_bag(folder: Path) -> Path:
    """The synthetic mission with header stamps in simulation time, recorded in 2024."""
    maker = MessageMaker(FMT)
    messages, _ = nav_mission(maker)
    shifted = [
        m
        if m.msgtype == "std_msgs/msg/Float64MultiArray"  # header-less: log time
        else restamped(maker, m, stamp_of(m) - EPOCH_NS + SIM_START_NS)
        for m in messages
    ]
    return write_bag(bag_path(folder, FMT), FMT, shifted)


def test_header_clock_on_another_time_base_is_said_once(tmp_path: Path) -> None:
    bag = _sim_time_bag(tmp_path)
    offset_s = inspect_bags([bag]).header_clock_offset_s
    assert offset_s is not None
    assert abs(offset_s - (EPOCH_NS - SIM_START_NS) / NS) < 0.01
    result = CliRunner().invoke(main, ["inspect", str(bag)])
    assert result.exit_code == 0, result.output
    assert result.output.count("header clock differs from the recorder by 54.0 years") == 1
    assert "(recorder ahead, 1704067158.0 s)" in result.output
    assert "1704067158000" not in result.output  # no per-topic "latency" of it, in ms
    document = json.loads(CliRunner().invoke(main, ["inspect", str(bag), "--json"]).output)
    assert abs(document["header_clock_offset_s"] - offset_s) < 1e-9


def test_recorder_clock_and_header_clock_agree(tmp_path: Path) -> None:
    maker = MessageMaker(FMT)
    messages, _ = nav_mission(maker)
    bag = write_bag(bag_path(tmp_path, FMT), FMT, messages)
    assert inspect_bags([bag]).header_clock_offset_s is None
    result = CliRunner().invoke(main, ["inspect", str(bag)])
    assert "header clock differs" not in result.output
    assert "3.0" in result.output  # the 3 ms latency of the synthetic mission


def test_without_a_terminal_every_column_is_whole(tmp_path: Path) -> None:
    bag = _sim_time_bag(tmp_path)
    result = CliRunner().invoke(main, ["inspect", str(bag)])  # stdout is not a terminal
    for word in ("samples", "invalid", "latency ms", "longest gap s", "/thrusters/input"):
        assert word in result.output
    assert "…" not in result.output
    assert max(len(line) for line in result.output.splitlines()) > 80


def test_time_difference_in_words() -> None:
    assert time_difference(7200.0) == "2.0 h (recorder ahead, 7200.0 s)"
    assert time_difference(-3 * 86400.0) == "3.0 days (header clock ahead, -259200.0 s)"
    assert time_difference(12.5) == "12.5 s"
