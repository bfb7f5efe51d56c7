"""The real Water Linked A50 recording (ROS 1, DVL only) through the A50 adapter."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.bag import inspect_bags, read_mission
from smoother.bag.adapters import Conversion
from smoother.bag.ingest import ingest
from smoother.bag.reader import open_bags
from smoother.bag.selective import selected_messages
from smoother.cli import main
from smoother.errors import BagError
from smoother.streams import DvlSamples
from tests.bag.bagkit import config_with

A50_BAG = Path(__file__).resolve().parents[2] / "data" / "waterlinked-a50" / "dvl_circle.bag"


def test_inspect_reads_the_dvl_and_flags_its_invalid_reports():
    result = inspect_bags([A50_BAG])
    assert result.storage == "ros1"
    assert result.mapping_from == "detected"
    assert result.mapping["dvl"].topic == "/dvl/data"
    stats = result.report.for_role("dvl")
    assert stats is not None
    assert (stats.messages, stats.samples, stats.invalid) == (378, 378, 75)
    assert stats.rate_hz == pytest.approx(10.0, abs=0.2)
    assert stats.stamp == "header"
    flagged = [f for f in result.report.findings if f.check.value == "dvl_invalid_flag"]
    assert [f.count for f in flagged] == [75]
    assert not result.navigable
    assert "no IMU topic" in result.report.failures[0].message


def test_the_stream_keeps_every_report_with_the_driver_flag_and_lost_altitudes_as_nan():
    with open_bags([A50_BAG]) as bags:
        flags, altitudes = [], []
        for conn, _, raw in selected_messages(bags, bags.connections("/dvl/data")):
            msg = bags.deserialize(raw, conn.msgtype)
            flags.append(msg.velocity_valid)  # type: ignore[attr-defined]
            altitudes.append(msg.altitude)  # type: ignore[attr-defined]
        config = config_with({"imu": {"topic": "/imu/data"}, "dvl": {"topic": "/dvl/data"}})
        dvl = ingest(bags, config.topics, Conversion.from_config(config)).streams["dvl"]
    assert isinstance(dvl, DvlSamples)
    np.testing.assert_array_equal(dvl.valid, np.array(flags))
    lost = np.array(altitudes) == -1.0
    assert lost.sum() == 25 and not np.any(dvl.valid[lost])
    np.testing.assert_array_equal(np.isnan(dvl.altitude), lost)
    assert dvl.beam_ranges.shape == (378, 4)
    assert np.all(np.isnan(dvl.cov_dvl))


def test_read_mission_fails_clearly_without_an_imu():
    config = config_with(
        {
            "imu": {"topic": "/imu/data"},
            "dvl": {"topic": "/dvl/data", "convention": "ned-frd"},
        }
    )
    with pytest.raises(BagError) as err:
        read_mission([A50_BAG], config)
    message = str(err.value)
    assert str(A50_BAG) in message and "/imu/data" in message
    assert "it has no imu topic at all" in message
    assert "\n" not in message


def test_inspect_with_a_config_checks_its_topics():
    config = config_with({"imu": {"topic": "/imu/data"}, "dvl": {"topic": "/dvl/data"}})
    result = inspect_bags([A50_BAG], config=config)
    assert result.mapping_from == "config"
    assert [f.check.value for f in result.report.failures] == ["missing_topic"]


def test_inspect_command_json_and_table():
    runner = CliRunner()
    out = runner.invoke(main, ["inspect", str(A50_BAG), "--json"])
    assert out.exit_code == 0, out.output
    document = json.loads(out.output)
    assert document["navigable"] is False
    assert document["topics"][0]["topic"] == "/dvl/data"
    dvl = document["validation"]["topics"][0]
    assert (dvl["samples"], dvl["invalid"]) == (378, 75)
    table = runner.invoke(main, ["inspect", str(A50_BAG)])
    assert table.exit_code == 0
    assert "/dvl/data" in table.output and "dvl_invalid_flag" in table.output
