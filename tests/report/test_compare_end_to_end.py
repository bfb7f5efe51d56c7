"""End to end: simulate a short mission, ``hydronav compare`` it against its truth, check
the metrics against what the truth implies, the files, the report and its screenshot."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.errors import EstimationError
from smoother.evaluation.metrics import trajectory_metrics
from smoother.evaluation.reference import TimedReference, load_reference
from smoother.pipeline.runs import ComparedRun
from smoother.tum import read_tum
from tests.report.test_report_synthetic import parse_report, png_size

DURATION_S = 60
REPO = Path(__file__).resolve().parents[2]


def broken_estimator(data, config, options, *, progress=None):
    """An estimator that always fails, to check that a comparison survives it."""
    raise EstimationError("no heading source: the magnetometer stream is empty")


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim") / "lake"
    result = CliRunner().invoke(
        main,
        [
            "simulate",
            "--scenario",
            "lake-transect",
            "--seed",
            "3",
            "--duration",
            str(DURATION_S),
            "-q",
            "-o",
            str(folder),
        ],
    )
    assert result.exit_code == 0, result.output
    return folder


@pytest.fixture(scope="module")
def compared(simulated: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``hydronav compare`` with the kinematic EKF and an estimator that always fails,
    in two worker processes (forked: they see the registry patched here)."""
    from smoother.pipeline import registry, runs

    out = tmp_path_factory.mktemp("cmp") / "out"
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(registry.ESTIMATORS, "broken", f"{__name__}:{broken_estimator.__name__}")
        patch.setattr(runs, "COMPARE_RUNS", (*runs.COMPARE_RUNS, ComparedRun("broken", "broken")))
        result = CliRunner().invoke(
            main,
            [
                "compare",
                str(simulated / "mission"),
                "--config",
                str(simulated / "config.toml"),
                "--estimator",
                "ekf-kinematic",
                "--estimator",
                "broken",
                "--jobs",
                "2",
                "-o",
                str(out),
            ],
        )
    assert result.exit_code == 0, result.output
    assert "simulator truth found beside the bag" in result.stderr
    assert f"report: {out / 'report.html'}" in result.stdout
    assert "broken" in result.stdout
    return out


def test_truth_against_itself_and_a_known_offset(simulated: Path) -> None:
    reference = load_reference(simulated / "truth.tum")
    assert isinstance(reference, TimedReference)
    assert reference.velocity_measured  # truth.csv beside truth.tum
    assert reference.c_n is not None
    truth = read_tum(simulated / "truth.tum")
    itself = trajectory_metrics(
        truth.t_ns, truth.p_n, truth.q_nb_wxyz, reference.v_n, reference, c_n=reference.c_n
    )
    assert itself.rms_3d_m == pytest.approx(0.0, abs=1e-6)  # files hold micrometres
    assert itself.heading_rms_deg == pytest.approx(0.0, abs=1e-6)
    assert itself.rpe_10m_rms_m == pytest.approx(0.0, abs=1e-6)
    assert itself.current_rms_m_s == pytest.approx(0.0, abs=1e-12)
    assert itself.distance_m > 10.0  # the lake transect's first minute
    offset = np.array([1.0, -2.0, 0.5])
    shifted = trajectory_metrics(
        truth.t_ns, truth.p_n + offset, truth.q_nb_wxyz, reference.v_n, reference
    )
    assert shifted.rms_horizontal_m == pytest.approx(math.sqrt(5.0))
    assert shifted.final_3d_m == pytest.approx(math.sqrt(5.25))
    assert shifted.final_horizontal_pct_distance == pytest.approx(
        100.0 * math.sqrt(5.0) / shifted.distance_m
    )


def test_compare_writes_every_file_and_sane_metrics(compared: Path) -> None:
    run = compared / "ekf-kinematic"
    for name in ("trajectory.tum", "trajectory.csv", "summary.json"):
        assert (run / name).is_file()
    document = json.loads((compared / "metrics.json").read_text(encoding="utf-8"))
    assert document["alignment"] == "none"
    assert "truth.tum" in document["reference"]
    row, failed = document["estimators"]
    assert row["status"] == "ok"
    assert failed["status"] == "failed"
    assert failed["error"] == "no heading source: the magnetometer stream is empty"
    error = (compared / "broken" / "error.txt").read_text(encoding="utf-8")
    assert "EstimationError" in error  # the traceback is kept
    # the kinematic EKF with DVL over the first minute of the lake transect (~18 m):
    # loose bounds that a broken frame, sign or time base would exceed
    assert row["distance_m"] > 10.0
    assert row["rms_horizontal_m"] < 1.5
    assert row["final_horizontal_pct_distance"] < 10.0
    assert row["heading_rms_deg"] < 5.0
    # paper mode: 0.11 m/s, the unmodelled accelerometer bias (docs/ekf.md); a frame error
    # gives about the cruise speed (0.3 m/s)
    assert row["velocity_rms_m_s"] < 0.15
    assert row["samples"] >= 10 * DURATION_S - 1  # 10 Hz output over the truth's span
    assert (compared / "metrics.csv").read_text(encoding="utf-8").startswith("estimator,status")


def test_report_parses_and_embeds_every_figure(compared: Path) -> None:
    html = (compared / "report.html").read_text(encoding="utf-8")
    assert "no heading source" in html  # the failed run's row
    parsed = parse_report(html)
    expected = [
        "top-view",
        "position-error",
        "surge-model-dvl",
        "yaw-rate-model-gyro",
        "dvl-timeline",
        "innovations",
    ]
    assert [i for i in parsed.ids if i.startswith("fig-")] == [f"fig-{n}" for n in expected]
    assert len(parsed.images) == len(expected)  # no water-current figure: the EKF has none
    for image in parsed.images:
        assert int(str(image["width"])) == 1200


@pytest.mark.skipif(shutil.which("chromium") is None, reason="chromium is not installed")
def test_report_renders_in_a_headless_browser(compared: Path, tmp_path: Path) -> None:
    shot = tmp_path / "report.png"
    result = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "screenshot_report.py"),
            str(compared / "report.html"),
            "-o",
            str(shot),
            "--height",
            "3000",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert png_size(shot.read_bytes()) == (1400, 3000)
    assert shot.stat().st_size > 50_000  # a rendered page, not a blank one


def test_json_output_alignment_and_an_explicit_reference(simulated: Path, tmp_path: Path) -> None:
    out = tmp_path / "aligned"
    result = CliRunner().invoke(
        main,
        [
            "compare",
            str(simulated / "mission"),
            "--config",
            str(simulated / "config.toml"),
            "--reference",
            str(simulated / "truth.tum"),
            "--align",
            "yaw",
            "--estimator",
            "ekf-kinematic",
            "--rate",
            "2",
            "-q",
            "--json",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)
    assert document["alignment"] == "yaw"
    (row,) = document["estimators"]
    assert row["alignment"] == "yaw"
    assert "alignment_yaw_deg" in row
    assert "given with --reference" in document["inputs"]["reference"]


def test_bad_input_is_one_line_and_leaves_nothing(simulated: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    out = tmp_path / "out"
    cable = tmp_path / "cable.csv"
    cable.write_text("north,east\n0,0\n10,0\n", encoding="utf-8")
    args = ["compare", str(simulated / "mission"), "--config", str(simulated / "config.toml")]
    result = runner.invoke(main, [*args, "--reference", str(cable), "--align", "-o", str(out)])
    assert result.exit_code == 1
    assert result.stderr.count("\n") == 1
    assert "untimed path" in result.stderr
    assert not out.exists()
    assert list(tmp_path.glob(".out.partial-*")) == []
    result = runner.invoke(main, [*args, "--estimator", "nope", "-o", str(out)])
    assert result.exit_code == 1
    assert "unknown run 'nope'" in result.stderr
    assert not out.exists()
    out.mkdir()
    result = runner.invoke(main, [*args, "--estimator", "ekf-kinematic", "-o", str(out)])
    assert result.exit_code == 1
    assert "exists already" in result.stderr
