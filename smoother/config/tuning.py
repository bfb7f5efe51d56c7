"""The optional ``[ekf]`` and ``[smoother]`` tables: the estimators' tuning, per vehicle.

Each key of ``[ekf]`` is a field of :class:`smoother.ekf.tuning.EkfTuning` (process
noise densities, initial sigmas), each key of ``[smoother]`` a numeric or boolean
field of :class:`smoother.graph.options.SmootherOptions` (noise floors, process
noises, current model, priors, solver settings); the values are in the SI units
those fields document (docs/config.md lists them). A key given replaces the
default; the rest keep theirs. What a run switches on the command line is not
tuning and is not accepted here: the sensors (``use_*``; ``--no-dvl``,
``--no-mag``, ``--no-hydro``), the DVL outages, the model calibration
(``--calibration``), and the smoother's robust kernels and magnetometer factor.

The loader checks every value by building the estimator's settings from it, so
``hydronav check-config`` reports a bad value as one line naming the file and key;
it imports the estimators only when one of the tables is present.
"""

from __future__ import annotations

import typing
from dataclasses import fields
from typing import Any

from smoother.config.model import Tuning
from smoother.config.tables import Table
from smoother.errors import ConfigError

#: The tuning tables, in the order they are written.
TUNING_TABLES: tuple[str, ...] = ("ekf", "smoother")

_UNIT = "SI unit of the setting, see docs/config.md"


def settings_class(table: str) -> type:
    """The dataclass whose fields ``table`` sets (imported on demand: the estimators)."""
    if table == "ekf":
        from smoother.ekf.tuning import EkfTuning

        return EkfTuning
    from smoother.graph.options import SmootherOptions

    return SmootherOptions


def tunable_settings(table: str) -> dict[str, Any]:
    """The settings ``table`` accepts and the type of each (``float``, ``int``, ``bool``, or a
    ``tuple[float, ...]`` of fixed length): the numeric and boolean fields of its dataclass,
    without the sensor switches ``use_*``."""
    cls = settings_class(table)
    hints = typing.get_type_hints(cls)
    accepted: dict[str, Any] = {}
    for f in fields(cls):
        hint = hints[f.name]
        if f.name.startswith("use_"):
            continue
        if hint in (float, int, bool) or (
            typing.get_origin(hint) is tuple and all(a is float for a in typing.get_args(hint))
        ):
            accepted[f.name] = hint
    return accepted


def parse_tuning(root: Table) -> Tuning:
    """Read ``[ekf]`` and ``[smoother]`` from the configuration's root table."""
    parsed: dict[str, dict[str, Any]] = {}
    for name in TUNING_TABLES:
        table = root.optional_table(name)
        parsed[name] = {} if table is None else _parse_table(table, name)
    return Tuning(ekf=parsed["ekf"], smoother=parsed["smoother"])


def _parse_table(t: Table, name: str) -> dict[str, Any]:
    accepted = tunable_settings(name)
    overrides: dict[str, Any] = {}
    for key, kind in accepted.items():
        if not t.has(key):
            t.raw(key, None)  # known: a misspelt key is matched against it
            continue
        if kind is bool:
            overrides[key] = t.boolean(key, default=False)
        elif kind is int:
            overrides[key] = t.integer(key, minimum=1)
        elif kind is float:
            overrides[key] = t.number(key, unit=_UNIT)
        else:  # tuple[float, ...] of one value per axis
            size = len(typing.get_args(kind))
            overrides[key] = tuple(t.vector(key, size, unit=_UNIT).tolist())
    for key in t.names():
        if key.startswith("use_"):
            raise t.error(
                key,
                "sensors are chosen per run, not tuned: use --no-dvl, --no-mag or --no-hydro "
                "on the command line",
            )
    t.finish()
    try:
        settings_class(name)(**overrides)
    except ConfigError as err:
        raise ConfigError(f"{t.source}: [{name}]: {err}") from None
    return overrides


def tuning_to_toml(tuning: Tuning) -> dict[str, dict[str, Any]]:
    """The non-empty tuning tables, for writing the configuration back."""
    return {
        name: {key: list(v) if isinstance(v, tuple) else v for key, v in tuning.of(name).items()}
        for name in TUNING_TABLES
        if tuning.of(name)
    }
