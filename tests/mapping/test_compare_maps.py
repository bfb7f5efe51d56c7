"""``hydronav compare`` maps every estimate: each run's seabed files and crossover check in its
summary.json, the metrics and the report; the EKF against the smoother, without truth."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from click.testing import CliRunner

from smoother.cli import main
from smoother.mapping.files import MESH_PLY, POINTS_PLY
from smoother.pipeline.seabed import unmappable
from tests.mapping.conftest import read_recording


def test_compare_maps_each_estimator(survey_on_disk: Path, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = [
        "compare",
        str(survey_on_disk / "mission"),
        "--config",
        str(survey_on_disk / "config.toml"),
        "-o",
        str(out),
        "--estimator",
        "ekf-kinematic",
        "--estimator",
        "isam2",
        "-q",
        "--json",
    ]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    rows = {row["estimator"]: row for row in json.loads(result.output)["estimators"]}
    for name in ("ekf-kinematic", "isam2"):
        summary = json.loads((out / name / "summary.json").read_text())
        crossovers = summary["seabed"]["crossovers"]
        assert crossovers["count"] == rows[name]["crossings"] >= 3
        assert crossovers["height_rms_m"] == rows[name]["crossover_height_rms_m"]
        assert (out / name / POINTS_PLY).is_file() and (out / name / MESH_PLY).is_file()
    # the paper's kinematic EKF drifts metres between the passes, the smoother centimetres:
    # its passes' seabeds disagree more, seen without the truth
    ekf, smoother = rows["ekf-kinematic"], rows["isam2"]
    assert ekf["crossover_height_rms_m"] > 2.0 * smoother["crossover_height_rms_m"]
    assert ekf["crossover_offset_rms_m"] > 5.0 * smoother["crossover_offset_rms_m"]
    assert ekf["rms_horizontal_m"] > 5.0 * smoother["rms_horizontal_m"]  # the truth agrees
    report = (out / "report.html").read_text()
    assert 'id="seabed"' in report and "Crossings of ekf-kinematic" in report
    assert 'id="fig-seabed-maps"' in report and 'id="fig-crossover-offsets"' in report


def test_a_mission_without_beam_ranges_is_not_mapped(survey_on_disk: Path) -> None:
    mission, config = read_recording(survey_on_disk)
    data = mission.data
    assert unmappable(data, config) is None
    assert data.dvl is not None
    no_ranges = dataclasses.replace(data.dvl, beam_ranges=np.zeros((len(data.dvl), 0)))
    reason = unmappable(dataclasses.replace(data, dvl=no_ranges), config)
    assert reason is not None and "no beam ranges" in reason
