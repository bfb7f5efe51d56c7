"""End to end from a simulated bag: ``hydronav reconstruct`` with the smoother (the default).

The command reads the bag with its config.toml, runs the smoother through the estimator
registry and writes OUT: the trajectory, the smoother's own files, report.html and
summary.json; a later mission without the DVL starts from the calibration.json of one with
it; a mission nothing can navigate, or a bad calibration file, fails in one line.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.calibration import CALIBRATION_JSON, read_calibration
from smoother.cli import main
from smoother.estimate import CSV_COLUMNS, read_trajectory_csv
from smoother.graph.outputs import (
    CAUSAL_CSV,
    CAUSAL_TUM,
    CURRENT_CSV,
    DVL_RESIDUALS_CSV,
    MAG_RESIDUALS_CSV,
)
from smoother.pipeline import registry as reconstruct
from smoother.simulate.recording import write_mission
from smoother.tum import read_tum

RESIDUAL_TAIL = ["nis [1]", "outlier [0/1]"]


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim") / "lake"
    write_mission(folder, "lake-transect", seed=3, duration_s=40.0)
    return folder


def _bag(folder: Path) -> Path:
    return next(p for p in folder.iterdir() if p.name.startswith("mission"))


def _invoke(mission: Path, out: Path, *extra: str) -> tuple[int, str]:
    args = ["reconstruct", str(_bag(mission)), "--config", str(mission / "config.toml")]
    result = CliRunner().invoke(main, [*args, *extra, "-q", "-o", str(out)])
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def default_run(mission: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The command without --estimator, with a 10 s DVL outage."""
    out = tmp_path_factory.mktemp("runs") / "default"
    code, output = _invoke(mission, out, "--dvl-outage", "10:20")
    assert code == 0, output
    return out


def _rows(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array(rows[1:], dtype=float)


def test_isam2_is_the_default_and_navigates(default_run: Path, mission: Path):
    assert reconstruct.DEFAULT_ESTIMATOR == "isam2"
    assert reconstruct.ESTIMATORS["isam2"] == "smoother.graph.estimator:isam2"
    summary = json.loads((default_run / "summary.json").read_text())
    assert summary["estimator"] == "isam2"
    assert summary["options"]["dvl_outages_s"] == [[10.0, 20.0]]
    estimate = read_trajectory_csv(default_run / "trajectory.csv")
    truth = read_tum(mission / "truth.tum")
    error = (
        estimate.p_n[:, :2]
        - np.array([np.interp(estimate.t_ns, truth.t_ns, truth.p_n[:, i]) for i in range(2)]).T
    )
    assert np.sqrt(np.mean(np.sum(error**2, axis=1))) < 0.2


def test_every_smoother_file_is_written_with_its_header(default_run: Path):
    expected = {
        "trajectory.tum",
        "trajectory.csv",
        "summary.json",
        "report.html",
        CAUSAL_TUM,
        CAUSAL_CSV,
        CURRENT_CSV,
        DVL_RESIDUALS_CSV,
        MAG_RESIDUALS_CSV,
        CALIBRATION_JSON,
    }
    assert {p.name for p in default_run.iterdir()} == expected
    smoothed = read_trajectory_csv(default_run / "trajectory.csv")
    causal = read_trajectory_csv(default_run / CAUSAL_CSV)
    assert causal.c_n is not None and len(causal) == len(smoothed)
    assert np.array_equal(read_tum(default_run / CAUSAL_TUM).t_ns, causal.t_ns)
    header, current = _rows(default_run / CURRENT_CSV)
    assert header == [
        "t_ns",
        *[f"c_n_{a} [m/s]" for a in ("north", "east", "down")],
        *[f"sigma_c_n_{a} [m/s]" for a in ("north", "east", "down")],
    ]
    assert current.shape == (len(smoothed), 7) and np.all(current[:, 4:] > 0.0)
    header, dvl = _rows(default_run / DVL_RESIDUALS_CSV)
    assert header[:4] == ["t_ns", "residual_x [m/s]", "residual_y [m/s]", "residual_z [m/s]"]
    assert header[-2:] == RESIDUAL_TAIL and dvl.shape[1] == 9
    assert set(np.unique(dvl[:, -1])) <= {0.0, 1.0}
    t_s = (dvl[:, 0] - smoothed.t_ns[0]) * 1e-9
    assert not np.any((t_s > 10.5) & (t_s < 19.5))  # no DVL report inside the outage
    header, mag = _rows(default_run / MAG_RESIDUALS_CSV)
    assert header[1] == "residual_direction_1 [rad]" and header[-2:] == RESIDUAL_TAIL
    assert mag.shape[0] > 0 and np.all(np.isfinite(mag[:, 1:]))
    calibration = read_calibration(default_run / CALIBRATION_JSON)
    assert set(calibration.axes) == {"surge", "sway"}
    assert calibration.axes["surge"].sigmas is not None
    assert tuple(_rows(default_run / "trajectory.csv")[0][: len(CSV_COLUMNS)]) == CSV_COLUMNS


def test_summary_has_the_mission_facts(default_run: Path):
    summary = json.loads((default_run / "summary.json").read_text())
    assert 35.0 < summary["duration_s"] <= 40.0 and summary["distance_m"] > 5.0
    assert 0.7 < summary["dvl_availability"] < 0.8  # 10 s of 40 s in the outage
    assert 0.0 <= summary["mean_current_m_s"] < 0.02  # the lake has no current
    assert 0.0 < summary["final_position_sigma_m"] < 0.5
    assert summary["keyframes"] > 40
    assert set(summary["timing_s"]) == {"read", "estimate", "verdict", "write", "report", "total"}
    assert summary["verdict"]["status"] == "ok", summary["verdict"]
    assert set(summary["stage_seconds"]) == {"plan", "forward", "batch", "marginals"}


def test_the_report_names_the_estimator_and_the_truth(default_run: Path):
    html = (default_run / "report.html").read_text()
    assert "isam2" in html and "truth.tum" in html


def test_a_mission_without_dvl_starts_from_an_earlier_calibration(
    default_run: Path, mission: Path, tmp_path: Path
):
    calibration = default_run / CALIBRATION_JSON
    out = tmp_path / "no-dvl"
    code, output = _invoke(mission, out, "--no-dvl", "--calibration", str(calibration))
    assert code == 0, output
    summary = json.loads((out / "summary.json").read_text())
    assert not summary["sensors"]["dvl"] and not summary["sensors"]["model_calibration"]
    used = summary["options"]["model_calibration"]
    scales = read_calibration(calibration).axes["surge"].scales
    assert used["source"] == str(calibration)
    assert (used["surge_model"]["drag_scale"], used["surge_model"]["thrust_scale"]) == scales
    assert any(f"surge ({scales[0]:.3f}, {scales[1]:.3f})" in n for n in summary["notes"])
    assert DVL_RESIDUALS_CSV not in {p.name for p in out.iterdir()}


def test_an_earlier_boresight_is_the_prior_of_the_next_run(
    default_run: Path, mission: Path, tmp_path: Path
):
    """A calibration.json with a ``dvl_boresight`` (as a run with
    ``calibrate_dvl_boresight`` writes it) turns the boresight on with that prior."""
    earlier = json.loads((default_run / CALIBRATION_JSON).read_text())
    earlier["dvl_boresight"] = {
        "rpy_deg": [0.2, -0.1, 1.5],
        "covariance_rad2": [[1e-6, 0.0, 0.0], [0.0, 1e-6, 0.0], [0.0, 0.0, 4e-6]],
    }
    calibration = tmp_path / "pattern.json"
    calibration.write_text(json.dumps(earlier))
    out = tmp_path / "with-boresight"
    code, output = _invoke(mission, out, "--no-report", "--calibration", str(calibration))
    assert code == 0, output
    written = json.loads((out / CALIBRATION_JSON).read_text())["dvl_boresight"]
    assert written["prior"]["rpy_deg"] == [0.2, -0.1, 1.5]
    # a tight prior on a 40 s transect: the estimate stays near it, its sigma under the prior's
    assert np.allclose(written["rpy_deg"], [0.2, -0.1, 1.5], atol=0.3)
    assert written["sigma_deg"][2] <= math.degrees(2e-3) + 1e-9


def test_bad_calibration_is_one_line_naming_file_and_key(mission: Path, tmp_path: Path):
    bad = tmp_path / "calibration.json"
    bad.write_text(json.dumps({"surge_model": {"drag_scale": 1.0, "thrust_scale": -2.0}}))
    out = tmp_path / "out"
    code, output = _invoke(mission, out, "--calibration", str(bad))
    assert code == 1 and len(output.strip().splitlines()) == 1
    assert str(bad) in output and "surge_model.thrust_scale" in output
    assert not out.exists()


def test_no_report_and_an_ekf_that_ignores_the_calibration(
    default_run: Path, mission: Path, tmp_path: Path
):
    out = tmp_path / "ekf"
    calibration = str(default_run / CALIBRATION_JSON)
    args = ["--estimator", "ekf-kinematic", "--no-report", "--calibration", calibration]
    code, output = _invoke(mission, out, *args)
    assert code == 0, output
    assert "ekf-kinematic does not use --calibration" in output
    assert sorted(p.name for p in out.iterdir()) == [
        "summary.json",
        "trajectory.csv",
        "trajectory.tum",
    ]


def test_no_velocity_source_is_one_line_and_exit_1(mission: Path, tmp_path: Path):
    out = tmp_path / "out"
    code, output = _invoke(mission, out, "--no-dvl", "--no-hydro", "--no-report")
    assert code == 1
    assert "nothing measures the velocity" in output
    assert len(output.strip().splitlines()) == 1
    assert not out.exists()
