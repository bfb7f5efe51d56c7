"""``hydronav compare --reference-topic``: the DVL's own dead reckoning as a run next to the
estimators, on a simulated torpedo AUV recording (dvl_msgs/DVLDR)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from smoother.cli import main


@pytest.fixture(scope="module")
def torpedo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim") / "torpedo"
    result = CliRunner().invoke(
        main,
        [
            "simulate",
            "--scenario",
            "torpedo-survey",
            "--seed",
            "2",
            "--duration",
            "30",
            "-q",
            "-o",
            str(folder),
        ],
    )
    assert result.exit_code == 0, result.output
    return folder


def _compare(torpedo: Path, topic: str, out: Path) -> Result:
    arguments = ["compare", str(torpedo / "mission"), "--config", str(torpedo / "config.toml")]
    arguments += ["--estimator", "isam2", "--reference-topic", topic, "-q", "-o", str(out)]
    return CliRunner().invoke(main, arguments)


def test_the_dead_reckoning_is_a_run_of_the_comparison(torpedo: Path, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = _compare(torpedo, "/dvl/position", out)
    assert result.exit_code == 0, result.output
    rows = {r["estimator"]: r for r in json.loads((out / "metrics.json").read_text())["estimators"]}
    assert set(rows) == {"isam2", "dvl-dead-reckoning"}
    dead_reckoning = rows["dvl-dead-reckoning"]
    assert dead_reckoning["status"] == "ok"
    # the DVL's own attitude starts 2 deg off and wanders: worse than the smoother, not absurd
    assert rows["isam2"]["rms_horizontal_m"] < dead_reckoning["rms_horizontal_m"] < 5.0
    assert (out / "dvl-dead-reckoning" / "trajectory.tum").is_file()
    summary = json.loads((out / "dvl-dead-reckoning" / "summary.json").read_text())
    assert "dvl_msgs/msg/DVLDR" in summary["source"]


def test_a_missing_topic_is_one_line_naming_the_ones_there_are(
    torpedo: Path, tmp_path: Path
) -> None:
    result = _compare(torpedo, "/nav/odom", tmp_path / "c")
    assert result.exit_code == 1
    assert "/nav/odom is not in the bag; trajectory topics there: /dvl/position" in result.output
    assert not (tmp_path / "c").exists()
