"""End to end from a simulated bag: ``hydronav reconstruct --estimator isam2``.

The command reads the bag with its config.toml, runs the smoother through the estimator
registry and writes OUT; a mission nothing can navigate fails in one line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother import reconstruct
from smoother.cli import main
from smoother.estimate import read_trajectory_csv
from smoother.simulate.recording import write_mission
from smoother.tum import read_tum


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim") / "lake"
    write_mission(folder, "lake-transect", seed=3, duration_s=40.0)
    return folder


def _bag(folder: Path) -> Path:
    return next(p for p in folder.iterdir() if p.name.startswith("mission"))


def test_reconstruct_with_isam2(mission: Path, tmp_path: Path):
    assert reconstruct.ESTIMATORS["isam2"] == "smoother.graph.estimator:isam2"
    out = tmp_path / "out"
    args = ["reconstruct", str(_bag(mission)), "--config", str(mission / "config.toml")]
    args += ["--estimator", "isam2", "--dvl-outage", "10:20", "-q", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["estimator"] == "isam2"
    assert summary["options"]["dvl_outages_s"] == [[10.0, 20.0]]
    estimate = read_trajectory_csv(out / "trajectory.csv")
    truth = read_tum(mission / "truth.tum")
    error = (
        estimate.p_n[:, :2]
        - np.array([np.interp(estimate.t_ns, truth.t_ns, truth.p_n[:, i]) for i in range(2)]).T
    )
    assert np.sqrt(np.mean(np.sum(error**2, axis=1))) < 0.2


def test_no_velocity_source_is_one_line_and_exit_1(mission: Path, tmp_path: Path):
    out = tmp_path / "out"
    args = ["reconstruct", str(_bag(mission)), "--config", str(mission / "config.toml")]
    args += ["--estimator", "isam2", "--no-dvl", "--no-hydro", "-q", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 1
    assert "nothing measures the velocity" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()
