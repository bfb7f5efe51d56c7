"""The ``[ekf]`` and ``[smoother]`` tuning tables: parsing, errors, round trip, effect."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w
from click.testing import CliRunner

from smoother.cli import main
from smoother.config import config_to_toml_dict, load_config
from smoother.config.loader import config_from_dict
from smoother.config.model import Tuning
from smoother.config.tuning import tunable_settings
from smoother.ekf.estimators import FilterKind, settings_from_options
from smoother.errors import ConfigError
from smoother.estimate import EstimatorOptions
from smoother.graph.estimator import smoother_options
from smoother.pipeline.registry import get_estimator
from tests.ekf.synthetic import static_mission
from tests.test_config import falcon_document, parse

TUNED: dict[str, dict[str, Any]] = {
    "smoother": {"heading_sigma_floor": 0.0005, "batch_max_iterations": 10, "hydro_sway": False},
    "ekf": {"model_linear_density": [0.03, 0.05, 0.05], "initial_position_sigma": 0.1},
}


def _tuned_document(**tables: dict[str, Any]) -> dict[str, Any]:
    return {**falcon_document(), **tables}


def test_tables_are_read_and_written_back() -> None:
    config = parse(_tuned_document(**TUNED))
    assert config.tuning.smoother == TUNED["smoother"]
    assert config.tuning.ekf == {
        "model_linear_density": (0.03, 0.05, 0.05),
        "initial_position_sigma": 0.1,
    }
    document = config_to_toml_dict(config)
    assert document["smoother"] == TUNED["smoother"] and document["ekf"] == TUNED["ekf"]
    assert config_from_dict(document, source="again.toml").tuning == config.tuning
    untuned = parse(falcon_document())
    assert untuned.tuning == Tuning()
    assert "ekf" not in config_to_toml_dict(untuned)


@pytest.mark.parametrize(
    ("tables", "message"),
    [
        (
            {"smoother": {"heading_sigma_flor": 0.001}},
            r'smoother\.heading_sigma_flor: unknown key: did you mean "heading_sigma_floor"',
        ),
        (
            {"smoother": {"use_dvl": False}},
            r"smoother\.use_dvl: sensors are chosen per run.*--no-dvl",
        ),
        ({"smoother": {"dvl_outages_s": [[0, 10]]}}, r"smoother\.dvl_outages_s: unknown key"),
        ({"smoother": {"lag_s": "5 s"}}, r"smoother\.lag_s: must be a finite number"),
        (
            {"smoother": {"heading_sigma_floor": -1.0}},
            r"\[smoother\]: smoother option heading_sigma_floor must be a positive number",
        ),
        (
            {"smoother": {"relinearize_skip": 0}},
            r"smoother\.relinearize_skip: must be an integer >= 1",
        ),
        (
            {"smoother": {"compute_marginals": 1}},
            r"smoother\.compute_marginals: must be true or false",
        ),
        (
            {"ekf": {"model_angular_density": [0.1, 0.1]}},
            r"ekf\.model_angular_density: must be 3 finite numbers",
        ),
        (
            {"ekf": {"jerk_density": -0.1}},
            r"\[ekf\]: EKF tuning: jerk_density must be finite and >= 0",
        ),
    ],
)
def test_bad_tuning_is_one_line_naming_file_and_key(tables: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=f"^test.toml: {message}"):
        parse(_tuned_document(**tables))


def test_tuning_sets_the_estimators_defaults_and_the_run_switches_the_sensors() -> None:
    config = parse(_tuned_document(**TUNED))
    chosen = smoother_options(EstimatorOptions(use_dvl=False), config)
    assert chosen.heading_sigma_floor == 0.0005 and chosen.batch_max_iterations == 10
    assert not chosen.hydro_sway and not chosen.use_dvl
    assert (
        smoother_options(EstimatorOptions(), parse(falcon_document())).heading_sigma_floor == 0.002
    )
    settings = settings_from_options(FilterKind.HYDRODYNAMIC, False, EstimatorOptions(), config)
    assert settings.tuning.model_linear_density == (0.03, 0.05, 0.05)
    assert settings.tuning.initial_position_sigma == 0.1


def test_the_registered_ekf_starts_from_the_tuned_uncertainty() -> None:
    """The horizontal position sigma at the start is ``[ekf] initial_position_sigma``."""
    config = parse(falcon_document())
    data = static_mission(config, duration_s=1.0)
    run = get_estimator("ekf-kinematic")
    default = run(data, config, EstimatorOptions())
    tuned_config = dataclasses.replace(config, tuning=Tuning(ekf={"initial_position_sigma": 2.0}))
    tuned = run(data, tuned_config, EstimatorOptions())
    assert np.sqrt(default.cov_p_n[0, 0, 0]) < 0.1
    assert np.sqrt(tuned.cov_p_n[0, 0, 0]) == pytest.approx(2.0, rel=1e-3)


def test_check_config_lists_the_tuning(tmp_path) -> None:
    path = tmp_path / "tuned.toml"
    path.write_text(tomli_w.dumps(_tuned_document(**TUNED)), encoding="utf-8")
    assert load_config(path).tuning.smoother["batch_max_iterations"] == 10
    result = CliRunner().invoke(main, ["check-config", str(path)])
    assert result.exit_code == 0, result.output
    assert "tuning [smoother] heading_sigma_floor = 0.0005\n" in result.output
    assert "tuning [smoother] batch_max_iterations = 10\n" in result.output
    assert "tuning [ekf] model_linear_density = (0.03, 0.05, 0.05)\n" in result.output


@pytest.mark.parametrize("table", ["ekf", "smoother"])
def test_docs_list_every_tunable_setting(table: str) -> None:
    text = (Path(__file__).parents[1] / "docs" / "config.md").read_text(encoding="utf-8")
    section = text.split("## `[ekf]` and `[smoother]`")[1].split("\n## ")[0]
    missing = [key for key in tunable_settings(table) if f"`{key}`" not in section]
    assert not missing
