"""``hydronav reconstruct`` and the estimator registry, end to end on a simulated bag."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.config.loader import load_config
from smoother.config.model import Tuning
from smoother.ekf.estimators import settings_from_options
from smoother.ekf.settings import FilterKind
from smoother.errors import ConfigError
from smoother.estimate import EstimatorOptions, read_trajectory_csv
from smoother.pipeline.reconstruct import reconstruct_mission
from smoother.pipeline.registry import ESTIMATORS, get_estimator
from smoother.simulate.recording import write_mission
from smoother.tum import read_tum
from tests.ekf.fixtures import falcon_config


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("sim") / "lake"
    write_mission(folder, "lake-transect", seed=3, duration_s=25.0)
    return folder


def test_registry() -> None:
    assert {"ekf-kinematic", "ekf-hydro", "rts-kinematic", "rts-hydro"} <= set(ESTIMATORS)
    for name in ESTIMATORS:
        assert callable(get_estimator(name))
    with pytest.raises(ConfigError, match="unknown estimator"):
        get_estimator("kalman-magic")


def test_options_the_ekfs_cannot_honour() -> None:
    with pytest.raises(ConfigError, match="ekf-kinematic"):
        settings_from_options(
            FilterKind.HYDRODYNAMIC, False, EstimatorOptions(use_hydro=False), falcon_config()
        )
    settings = settings_from_options(
        FilterKind.KINEMATIC, True, EstimatorOptions(extended=True, use_dvl=False), falcon_config()
    )
    assert settings.extended and settings.smooth and not settings.dvl_fused
    assert settings.gate_probability is not None


def test_reconstruct_mission_library_call(mission: Path, tmp_path: Path) -> None:
    tuning = Tuning(ekf={"model_linear_density": (0.03, 0.05, 0.05)})
    config = dataclasses.replace(load_config(mission / "config.toml"), tuning=tuning)
    summary = reconstruct_mission(
        [mission / "mission"], config, "ekf-kinematic", tmp_path, options=EstimatorOptions()
    ).summary
    assert summary["tuning"] == {"ekf": {"model_linear_density": [0.03, 0.05, 0.05]}}
    for key in ("duration_s", "distance_m", "dvl_availability", "final_position_sigma_m"):
        assert summary[key] is not None
    assert 20.0 < summary["duration_s"] <= 25.0
    assert 0.5 < summary["dvl_availability"] <= 1.0
    assert json.loads((tmp_path / "summary.json").read_text())["estimator"] == "ekf-kinematic"
    estimate = read_trajectory_csv(tmp_path / "trajectory.csv")
    truth = read_tum(mission / "truth.tum")
    inside = (estimate.t_ns >= truth.t_ns[0]) & (estimate.t_ns <= truth.t_ns[-1])
    p_truth = np.stack(
        [np.interp(estimate.t_ns[inside], truth.t_ns, truth.p_n[:, i]) for i in range(3)], axis=1
    )
    error = np.hypot(*(estimate.p_n[inside, :2] - p_truth[:, :2]).T)
    assert float(np.max(error)) < 1.0  # 25 s with the DVL: decimetres


def test_command_writes_outputs_and_refuses_to_overwrite(mission: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = [
        "reconstruct",
        str(mission / "mission"),
        "--config",
        str(mission / "config.toml"),
        "--estimator",
        "rts-hydro",
        "--extended",
        "--dvl-outage",
        "5:10",
        "-q",
        "--json",
        "-o",
        str(out),
    ]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [
        "report.html",
        "summary.json",
        "trajectory.csv",
        "trajectory.tum",
    ]
    summary = json.loads(result.output)
    assert summary["estimator"] == "rts-hydro" and summary["mode"] == "extended"
    assert summary["options"]["dvl_outages_s"] == [[5.0, 10.0]]
    again = CliRunner().invoke(main, args)
    assert again.exit_code == 1
    assert again.output.count("\n") == 1 and "exists already" in again.output


def test_command_rejects_bad_options(mission: Path, tmp_path: Path) -> None:
    base = ["reconstruct", str(mission / "mission"), "--config", str(mission / "config.toml")]
    bad_outage = CliRunner().invoke(main, [*base, "--dvl-outage", "10", "-o", str(tmp_path / "a")])
    assert bad_outage.exit_code == 2 and "START:END" in bad_outage.output
    unknown = CliRunner().invoke(main, [*base, "--estimator", "nope", "-o", str(tmp_path / "b")])
    assert unknown.exit_code == 1 and "unknown estimator" in unknown.output
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_estimator_files_are_written(mission: Path, tmp_path: Path, monkeypatch) -> None:
    import dataclasses

    from smoother.pipeline import reconstruct

    ekf = get_estimator("ekf-kinematic")

    def with_files(data, config, options, *, progress=None):
        estimate = ekf(data, config, options, progress=progress)
        return dataclasses.replace(estimate, files={"extra.csv": "a,b\n1,2\n"})

    monkeypatch.setattr(reconstruct, "get_estimator", lambda name: with_files)
    config = load_config(mission / "config.toml")
    reconstruct_mission([mission / "mission"], config, "ekf-kinematic", tmp_path)
    assert (tmp_path / "extra.csv").read_text() == "a,b\n1,2\n"
