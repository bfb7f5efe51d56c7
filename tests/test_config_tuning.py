"""The ``[ekf]`` and ``[smoother]`` tuning tables: parsing, errors, round trip, effect."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import typing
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
from smoother.config.tuning import EKF_TUNING, SMOOTHER_TUNING, Kind, TuningTable
from smoother.ekf.estimators import settings_from_options
from smoother.ekf.settings import FilterKind
from smoother.ekf.tuning import EkfTuning
from smoother.errors import ConfigError
from smoother.estimate import EstimatorOptions
from smoother.graph.estimator import smoother_options
from smoother.graph.options import SmootherOptions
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
        (
            {"ekf": {"model_linear_density": [0.03, -0.05, 0.05]}},
            r"\[ekf\]: EKF tuning: model_linear_density must be finite and >= 0, "
            r"got \(0\.03, -0\.05, 0\.05\)$",
        ),
        (  # against the default keyframe_max_interval_s
            {"smoother": {"keyframe_min_interval_s": 0.6}},
            r"\[smoother\]: smoother options: keyframe_min_interval_s must be below "
            "keyframe_max_interval_s$",
        ),
        (
            {"smoother": {"lag_s": 0.5}},
            r"\[smoother\]: smoother option lag_s \(0\.5 s\) must span at least two keyframe "
            r"intervals \(1\.0 s\)$",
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


def _tunable_fields(cls: type) -> list[tuple[str, Kind, int, Any]]:
    """Name, kind, size and default of the numeric, boolean and float-tuple fields of
    ``cls``, without the sensor switches ``use_*``."""
    hints = typing.get_type_hints(cls)
    tunable = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        args = typing.get_args(hint)
        if f.name.startswith("use_"):
            continue
        if hint in (float, int, bool):
            kind = {float: Kind.NUMBER, int: Kind.COUNT, bool: Kind.SWITCH}[hint]
            tunable.append((f.name, kind, 1, f.default))
        elif typing.get_origin(hint) is tuple and all(a is float for a in args):
            tunable.append((f.name, Kind.AXES, len(args), f.default))
    return tunable


@pytest.mark.parametrize(
    ("declared", "settings"), [(EKF_TUNING, EkfTuning), (SMOOTHER_TUNING, SmootherOptions)]
)
def test_the_declared_keys_are_the_tunable_fields_of_the_settings(
    declared: TuningTable, settings: type
) -> None:
    """The configuration declares the keys without importing the estimators: the
    declarations must follow the settings' fields (names, order, kind, size, default)."""
    assert [(s.name, s.kind, s.size, s.default) for s in declared.settings] == _tunable_fields(
        settings
    )


def test_reading_the_tuning_loads_no_estimator(tmp_path) -> None:
    path = tmp_path / "tuned.toml"
    path.write_text(tomli_w.dumps(_tuned_document(**TUNED)), encoding="utf-8")
    script = (
        "import sys; from smoother.config import load_config; "
        f"assert load_config({str(path)!r}).tuning.smoother; "
        "print([m for m in sys.modules if m.startswith(('smoother.ekf', 'smoother.graph', "
        "'smoother.bag', 'gtsam', 'numba'))])"
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "[]"


@pytest.mark.parametrize("declared", [EKF_TUNING, SMOOTHER_TUNING])
def test_docs_list_every_tunable_setting_with_its_unit(declared: TuningTable) -> None:
    """Each row of the docs' tables names keys and their units (one for all, or one each)."""
    text = (Path(__file__).parents[1] / "docs" / "config.md").read_text(encoding="utf-8")
    section = text.split("## `[ekf]` and `[smoother]`")[1].split("\n## ")[0]
    ekf, smoother = section.split("\n`[ekf]` (")[1].split("\n`[smoother]` (")
    documented: dict[str, str] = {}
    for line in (ekf if declared is EKF_TUNING else smoother).splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if not line.startswith("| `") or len(cells) < 2:
            continue
        keys = [k.strip().strip("`") for k in cells[0].split(",")]
        units = [u.strip() for u in cells[1].split(",")]
        if len(units) == 1:
            units *= len(keys)
        documented.update(zip(keys, units, strict=True))
    expected = {s.name: s.unit or s.kind.value for s in declared.settings}
    assert {key: documented.get(key) for key in expected} == expected
