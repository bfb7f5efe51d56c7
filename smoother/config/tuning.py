"""The optional ``[ekf]`` and ``[smoother]`` tables: the estimators' tuning, per vehicle.

This module declares every key the two tables accept (:data:`EKF_TUNING`,
:data:`SMOOTHER_TUNING`): its kind (a number, a count >= 1, a boolean, or one number per
body axis), its unit, its default and its range. The keys of ``[ekf]`` are the fields of
:class:`smoother.ekf.tuning.EkfTuning` (process noise densities, initial sigmas), those
of ``[smoother]`` the numeric and boolean fields of
:class:`smoother.graph.options.SmootherOptions` (noise floors, process noises, current
model, priors, solver settings); tests/test_config_tuning.py checks that the declarations
and those fields agree (names, order, kinds, defaults), and docs/config.md lists them with
their units. A key given replaces the default; the rest keep theirs. What a run switches on
the command line is not tuning and is not accepted here: the sensors (``use_*``;
``--no-dvl``, ``--no-mag``, ``--no-hydro``), the DVL outages, the model calibration
(``--calibration``), and the smoother's robust kernels and magnetometer factor.

The loader checks every value against its declaration (:meth:`TuningTable.check`: the
range of each value, then the relations between keys, with the defaults for the keys not
given) and keeps the table as read, so ``hydronav check-config`` reports a bad value as one
line naming the file, the table and the key without loading an estimator. The estimators
build their settings from the table once per run; the settings' own validation applies the
same :meth:`TuningTable.check`, for settings built in Python.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from smoother.config.model import Tuning
from smoother.config.tables import Table
from smoother.errors import ConfigError

#: A tuning value as the table holds it.
Value = float | int | bool | tuple[float, ...]

_UNIT = "SI unit of the setting, see docs/config.md"


class Kind(Enum):
    """What a setting's value is."""

    NUMBER = "number"  # a finite float
    COUNT = "count"  # an integer >= 1
    SWITCH = "boolean"  # true or false
    AXES = "per-axis numbers"  # a fixed-length tuple of finite floats, one per body axis


class Bound(Enum):
    """The range of a number (of each number of an ``AXES`` setting); the value completes
    the sentence ``... must be <value>``."""

    NONE = "any value"  # counts (>= 1 by their kind) and switches
    NONNEGATIVE = "finite and >= 0"
    POSITIVE = "a positive number"

    def holds(self, value: Value) -> bool:
        """Whether ``value`` lies in this range."""
        if self is Bound.NONE:
            return True
        values = np.atleast_1d(np.asarray(value, dtype=float))
        if not np.all(np.isfinite(values)):
            return False
        return bool(np.all(values > 0.0) if self is Bound.POSITIVE else np.all(values >= 0.0))


@dataclass(frozen=True)
class Setting:
    """One tunable key: its ``kind``, ``unit`` (``""`` for counts and switches), ``default``
    (an ``AXES`` default has one value per axis) and the ``bound`` of its numbers."""

    name: str
    kind: Kind
    unit: str
    default: Value
    bound: Bound = Bound.NONE

    @property
    def size(self) -> int:
        """The number of values of an ``AXES`` setting (1 for the others)."""
        return len(self.default) if isinstance(self.default, tuple) else 1


#: A rule over several keys: the values (every key, defaults filled in) -> the problem, or None.
Relation = Callable[[Mapping[str, Any]], str | None]


@dataclass(frozen=True)
class TuningTable:
    """The declaration of one tuning table: its ``settings`` in order, the ``relations``
    between them, and how messages name a setting (``subject``, ``{name}`` replaced)."""

    name: str
    subject: str
    settings: tuple[Setting, ...]
    relations: tuple[Relation, ...] = ()

    @property
    def defaults(self) -> dict[str, Value]:
        """Every key's default."""
        return {s.name: s.default for s in self.settings}

    def check(self, values: Mapping[str, Any]) -> None:
        """Raise a :class:`ConfigError` for the first value of ``values`` (one per key of the
        table) outside its bound, in declaration order, then for the first broken relation."""
        for setting in self.settings:
            value = values[setting.name]
            if not setting.bound.holds(value):
                subject = self.subject.format(name=setting.name)
                raise ConfigError(f"{subject} must be {setting.bound.value}, got {value}")
        for relation in self.relations:
            problem = relation(values)
            if problem is not None:
                raise ConfigError(problem)


def _ekf(name: str, unit: str, default: float | tuple[float, float, float]) -> Setting:
    kind = Kind.AXES if isinstance(default, tuple) else Kind.NUMBER
    return Setting(name, kind, unit, default, Bound.NONNEGATIVE)


def _smoother(name: str, unit: str, default: float) -> Setting:
    return Setting(name, Kind.NUMBER, unit, default, Bound.POSITIVE)


def _count(name: str, default: int) -> Setting:
    return Setting(name, Kind.COUNT, "", default)


def _switch(name: str, default: bool) -> Setting:
    return Setting(name, Kind.SWITCH, "", default)


#: ``[ekf]``: the fields of :class:`smoother.ekf.tuning.EkfTuning` (both EKFs).
EKF_TUNING = TuningTable(
    name="ekf",
    subject="EKF tuning: {name}",
    settings=(
        _ekf("jerk_density", "m/s^3/sqrt(Hz)", 0.05),
        _ekf("angular_acceleration_density", "rad/s^2/sqrt(Hz)", 0.05),
        _ekf("angular_acceleration_rms", "rad/s^2", 0.05),
        _ekf("model_linear_density", "m/s^2/sqrt(Hz)", (0.05, 0.05, 0.05)),
        _ekf("model_angular_density", "rad/s^2/sqrt(Hz)", (0.1, 0.1, 0.1)),
        _ekf("initial_position_sigma", "m", 0.05),
        _ekf("initial_velocity_sigma", "m/s", 0.1),
        _ekf("initial_acceleration_sigma", "m/s^2", 0.2),
        _ekf("initial_roll_pitch_sigma", "rad", math.radians(2.0)),
        _ekf("initial_yaw_sigma", "rad", math.radians(5.0)),
        _ekf("initial_angular_rate_sigma", "rad/s", 0.02),
        _ekf("initial_angular_acceleration_sigma", "rad/s^2", 0.1),
        _ekf("alignment_window_s", "s", 0.5),
    ),
)


def _keyframe_spacing(values: Mapping[str, Any]) -> str | None:
    if values["keyframe_min_interval_s"] >= values["keyframe_max_interval_s"]:
        return "smoother options: keyframe_min_interval_s must be below keyframe_max_interval_s"
    return None


def _lag_spans_two_keyframes(values: Mapping[str, Any]) -> str | None:
    lag_s, interval_s = values["lag_s"], values["keyframe_max_interval_s"]
    if lag_s < 2.0 * interval_s:
        return (
            f"smoother option lag_s ({lag_s} s) must span at least two keyframe "
            f"intervals ({2.0 * interval_s} s)"
        )
    return None


#: ``[smoother]``: the numeric and boolean fields of
#: :class:`smoother.graph.options.SmootherOptions`, except the sensor switches ``use_*``.
SMOOTHER_TUNING = TuningTable(
    name="smoother",
    subject="smoother option {name}",
    settings=(
        _smoother("keyframe_max_interval_s", "s", 0.5),
        _smoother("keyframe_min_interval_s", "s", 0.2),
        _switch("hydro_sway", True),
        _smoother("angular_acceleration_window_s", "s", 0.1),
        _smoother("dvl_sigma_floor", "m/s", 0.005),
        _smoother("heading_sigma_floor", "rad", 0.002),
        _smoother("depth_sigma_floor", "m", 0.005),
        _smoother("mag_window_s", "s", 0.2),
        _smoother("ahrs_sigma_floor", "rad", 0.002),
        _smoother("ahrs_window_s", "s", 0.2),
        _smoother("model_interval_s", "s", 1.0),
        _smoother("model_step_s", "s", 0.2),
        _smoother("surge_process_noise", "m/s/sqrt(s)", 0.01),
        _smoother("sway_process_noise", "m/s/sqrt(s)", 0.01),
        _smoother("current_random_walk", "m/s/sqrt(s)", 1.0e-3),
        _smoother("current_prior_sigma", "m/s", 0.5),
        _smoother("current_vertical_sigma", "m/s", 1.0e-3),
        _smoother("current_sigma_without_dvl", "m/s", 0.02),
        _switch("calibrate_model", True),
        _smoother("model_scale_prior_sigma", "1", 0.3),
        _switch("calibrate_dvl_scale", True),
        _smoother("dvl_scale_prior_sigma", "1", 0.003),
        _switch("calibrate_dvl_boresight", False),
        _smoother("dvl_boresight_prior_sigma", "rad", math.radians(2.0)),
        _smoother("initial_position_sigma", "m", 0.01),
        _smoother("initial_roll_pitch_sigma", "rad", math.radians(2.0)),
        _smoother("initial_yaw_sigma", "rad", math.radians(5.0)),
        _smoother("initial_velocity_sigma", "m/s", 0.5),
        _smoother("alignment_window_s", "s", 1.0),
        _smoother("lag_s", "s", 5.0),
        _smoother("relinearize_threshold", "tangent units", 0.05),
        _count("relinearize_skip", 1),
        _count("batch_max_iterations", 20),
        _smoother("batch_relative_tolerance", "1", 1.0e-5),
        _switch("compute_marginals", True),
        _switch("causal_covariance", True),
        _smoother("max_imu_gap_s", "s", 1.0),
        _smoother("outlier_threshold", "sigmas", 4.0),
    ),
    relations=(_keyframe_spacing, _lag_spans_two_keyframes),
)

#: The declared tuning tables, in the order they are written.
DECLARED_TABLES: tuple[TuningTable, ...] = (EKF_TUNING, SMOOTHER_TUNING)
#: Their names.
TUNING_TABLES: tuple[str, ...] = tuple(declared.name for declared in DECLARED_TABLES)


def parse_tuning(root: Table) -> Tuning:
    """Read ``[ekf]`` and ``[smoother]`` from the configuration's root table."""
    parsed: dict[str, dict[str, Value]] = {}
    for declared in DECLARED_TABLES:
        table = root.optional_table(declared.name)
        parsed[declared.name] = {} if table is None else _parse_table(table, declared)
    return Tuning(ekf=parsed["ekf"], smoother=parsed["smoother"])


def _parse_table(t: Table, declared: TuningTable) -> dict[str, Value]:
    overrides: dict[str, Value] = {}
    for setting in declared.settings:
        if not t.has(setting.name):
            t.raw(setting.name, None)  # known: a misspelt key is matched against it
            continue
        overrides[setting.name] = _read(t, setting)
    for key in t.names():
        if key.startswith("use_"):
            raise t.error(
                key,
                "sensors are chosen per run, not tuned: use --no-dvl, --no-mag or --no-hydro "
                "on the command line",
            )
    t.finish()
    try:
        declared.check({**declared.defaults, **overrides})
    except ConfigError as err:
        raise ConfigError(f"{t.source}: [{declared.name}]: {err}") from None
    return overrides


def _read(t: Table, setting: Setting) -> Value:
    key = setting.name
    if setting.kind is Kind.SWITCH:
        return t.boolean(key, default=False)
    if setting.kind is Kind.COUNT:
        return t.integer(key, minimum=1)
    if setting.kind is Kind.NUMBER:
        return t.number(key, unit=_UNIT)
    return tuple(t.vector(key, setting.size, unit=_UNIT).tolist())


def tuning_to_toml(tuning: Tuning) -> dict[str, dict[str, Any]]:
    """The non-empty tuning tables, for writing the configuration back."""
    return {
        name: {key: list(v) if isinstance(v, tuple) else v for key, v in tuning.of(name).items()}
        for name in TUNING_TABLES
        if tuning.of(name)
    }
