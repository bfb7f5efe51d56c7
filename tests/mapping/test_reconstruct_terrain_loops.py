"""``hydronav reconstruct --terrain-loops`` from a recording on disk: the rounds run, their
closures and the map's crossovers before and after go to summary.json and the report;
with another estimator it stops in one line."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from smoother.cli import main


def _args(survey: Path, out: Path, *extra: str) -> list[str]:
    return [
        "reconstruct",
        str(survey / "mission"),
        "--config",
        str(survey / "config.toml"),
        "--terrain-loops",
        "-o",
        str(out),
        "-q",
        *extra,
    ]


def test_reconstruct_closes_loops_on_the_recording(survey_on_disk: Path, tmp_path: Path) -> None:
    out = tmp_path / "loops"
    result = CliRunner().invoke(main, _args(survey_on_disk, out, "--map"))
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    loops = summary["terrain_loops"]
    assert 2 <= loops["rounds"] == len(loops["round_list"])
    assert loops["closures"] >= 2 and loops["accepted"] + loops["rejected"] == loops["closures"]
    first = loops["round_list"][0]
    assert first["kernel"] == "huber" and first["closure_list"]
    for closure in first["closure_list"]:
        assert closure["status"] in ("determined", "partly determined")
        assert len(closure["keyframes"]) == 2 and closure["keyframes"][0] < closure["keyframes"][1]
    # the map written is the last round's (what the closures gain is measured on drifting
    # surveys, tests/pipeline: this one's smoother is already within centimetres)
    after = loops["crossovers_after"]["height_rms_m"]
    assert summary["seabed"]["crossovers"]["height_rms_m"] == after
    assert after < 0.1 and loops["crossovers_before"]["height_rms_m"] < 0.1
    assert "without the terrain loop closures" in summary["covariances"]
    report = (out / "report.html").read_text()
    assert 'id="terrain-loops"' in report


def test_terrain_loops_need_the_smoother(survey_on_disk: Path, tmp_path: Path) -> None:
    out = tmp_path / "ekf"
    result = CliRunner().invoke(main, _args(survey_on_disk, out, "--estimator", "ekf-kinematic"))
    assert result.exit_code == 1
    assert "--terrain-loops closes loops in the smoother" in result.output
    assert "Traceback" not in result.output
    assert not out.exists()
