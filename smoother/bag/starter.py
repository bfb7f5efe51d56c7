"""``hydronav init``: a complete, commented configuration to start from, made from a bag.

:func:`starter_config` starts from the text of a packaged vehicle (``vehicle``)
or of ``smoother/data/starter.toml`` (a generic vehicle, every key explained,
and sensor defaults by class with their source), and from the bag:

1. ``[topics]`` as ``hydronav inspect --suggest-config`` proposes them, with
   its comments; a sensor the bag lacks is left out, a sensor the template
   lacks is taken from the starter's defaults for its class;
2. each ``[sensors.*] rate_hz`` as measured (1 / median sample interval);
3. the fixes the inspection's findings propose (:class:`~smoother.bag.findings.ConfigFix`:
   the gyro, accelerometer and magnetometer units, the DVL mounting fitted from
   IMU and DVL unless that fit leaves residuals well above the DVL's noise),
   re-inspecting until none is left (at most :data:`MAX_ROUNDS`);
4. without a packaged vehicle, the geomagnetic field measured in the bag
   (magnitude and inclination against gravity; the declination cannot be seen
   and is 0 until set), and the thrusters left commented out: the generic
   vehicle cannot predict the motion, so the smoother runs without its model
   until ``[vehicle]`` is the real one.

The text keeps the template's comments where its values stand, says where a
value came from in a comment where it changed, and loads as it is.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smoother.bag.dvl_mounting import explains_data
from smoother.bag.findings import Check, ConfigFix, Decision, ValidationReport
from smoother.bag.inspect import InspectionResult, inspect_bags
from smoother.bag.mission import read_mission
from smoother.config.loader import config_from_dict, parse_config
from smoother.config.model import Config
from smoother.config.packaged import packaged_vehicle_path, starter_path
from smoother.config.toml_text import dumps
from smoother.config.topics import topics_to_toml
from smoother.errors import BagError
from smoother.roles import Role

#: Rounds of fixes at most (the bag is inspected again after each).
MAX_ROUNDS = 4
#: The table of the DVL mounting fix.
MOUNTING_TABLE = "sensors.dvl.mounting"
#: The ``[sensors]`` table of each role.
SENSOR_TABLES: dict[Role, str] = {
    Role.IMU: "imu",
    Role.MAGNETOMETER: "magnetometer",
    Role.DVL: "dvl",
    Role.DEPTH: "depth",
    Role.THRUSTERS: "thrusters",
}


@dataclass(frozen=True)
class Starter:
    """What :func:`starter_config` made: the TOML ``text``, the configuration it loads to,
    the last inspection, and ``notes``: what the user must still check or set."""

    text: str
    config: Config
    inspection: InspectionResult
    notes: tuple[str, ...]


def starter_config(
    paths: Sequence[Path], *, vehicle: str | None = None, msg_dir: Path | None = None
) -> Starter:
    """A configuration for the mission in ``paths`` (see the module doc)."""
    template_path = packaged_vehicle_path(vehicle) if vehicle else starter_path()
    template_text = template_path.read_text(encoding="utf-8")
    template = parse_config(template_text, source=str(template_path), path=template_path)
    defaults = parse_config(starter_path().read_text(encoding="utf-8"), source="starter")
    label = ", ".join(str(p) for p in paths)

    inspection = inspect_bags(paths, config=template, msg_dir=msg_dir)
    suggestion = inspection.suggestion
    assert suggestion is not None  # inspect_bags always detects
    document: dict[str, Any] = {
        "vehicle": copy.deepcopy(template.raw["vehicle"]),
        "sensors": _sensor_tables(template.raw, defaults.raw, set(suggestion.topics)),
        "topics": topics_to_toml(suggestion.topics),
    }
    notes: dict[str, str] = {}
    table_notes = {f"topics.{role}": list(c) for role, c in suggestion.comments.items()}
    applied: list[ConfigFix] = []
    config = template
    for _ in range(MAX_ROUNDS):
        _measured_rates(document, inspection.report, notes)
        fixes = [
            f.fix
            for f in inspection.report.findings
            if f.fix is not None and f.fix not in applied and _applies(document, f.fix)
        ]
        doubtful = _doubtful_mounting(inspection, config)
        if doubtful is not None:
            fixes = [f for f in fixes if f.table != MOUNTING_TABLE]
        if not fixes:
            break
        for fix in fixes:
            _apply(document, fix, notes, table_notes)
            applied.append(fix)
        config = config_from_dict(document, source=f"the configuration for {label}")
        inspection = inspect_bags(paths, config=config, msg_dir=msg_dir)

    advice: list[str] = [] if doubtful is None else [doubtful]
    failing = [f for f in inspection.report.failures if f.role == Role.THRUSTERS.value]
    left_out: dict[str, Any] = {}
    if Role.THRUSTERS.value in document["topics"] and (vehicle is None or failing):
        left_out = {
            "sensors": {"thrusters": document["sensors"].pop(SENSOR_TABLES[Role.THRUSTERS])},
            "topics": {
                role.value: document["topics"].pop(role.value)
                for role in (Role.THRUSTERS, Role.FINS)  # the fins act only with the model
                if role.value in document["topics"]
            },
        }
        removed = [f"{group}.{name}." for group, tables in left_out.items() for name in tables]
        for key in [k for k in notes if any(k.startswith(prefix) for prefix in removed)]:
            del notes[key]  # their keys are in the commented tables now
        advice.append(
            "the thruster inputs are left out (commented at the end): "
            + (
                "; ".join(f.message for f in failing)
                if failing
                else "give [vehicle] your vehicle's values and thrusters, then add them"
            )
        )
    config = config_from_dict(document, source=f"the configuration for {label}")
    if vehicle is None:
        _measured_field(
            paths, config, msg_dir=msg_dir, document=document, notes=notes, advice=advice
        )
        config = config_from_dict(document, source=f"the configuration for {label}")
    text = dumps(
        document,
        template=template_text,
        header=f"configuration for {label}\nmade by `hydronav init`: check every value",
        notes=notes,
        table_notes=table_notes,
    )
    if left_out:
        text += _commented(left_out, suggestion.comments.get(Role.THRUSTERS.value, []))
    parse_config(text, source="the written configuration")  # it loads as it is
    advice.extend(
        f.message
        for f in inspection.report.findings
        if f.decision is Decision.FAIL
        and f.role != Role.THRUSTERS.value
        and f.role not in left_out.get("topics", {})  # the model's inputs, commented out
        and not (doubtful is not None and f.check is Check.DVL_MOUNTING)
    )
    return Starter(text=text, config=config, inspection=inspection, notes=tuple(advice))


def _doubtful_mounting(inspection: InspectionResult, config: Config) -> str | None:
    """Why the DVL mounting fitted from the data is not applied, if it is not: it does not
    explain the data (:func:`~smoother.bag.dvl_mounting.explains_data`), so neither do its
    angles."""
    fit, dvl = inspection.dvl_mounting, config.sensors.dvl
    if fit is None or dvl is None or explains_data(fit):
        return None
    return (
        f"the DVL mounting fitted from the data leaves a residual of "
        f"{fit.residual_m_s * 1e3:.0f} mm/s where the configured IMU and DVL noise explain "
        f"{fit.expected_m_s * 1e3:.0f} mm/s: it does not explain the data and is not applied; "
        "check [sensors.dvl] mounting on the vehicle"
    )


def _sensor_tables(
    template: dict[str, Any], defaults: dict[str, Any], roles: set[str]
) -> dict[str, Any]:
    """The ``[sensors]`` of the roles the bag has: the template's, else the class defaults."""
    sensors: dict[str, Any] = {}
    for role, name in SENSOR_TABLES.items():
        if role.value not in roles:
            continue
        source = template["sensors"] if name in template["sensors"] else defaults["sensors"]
        sensors[name] = copy.deepcopy(source[name])
    return sensors


def _measured_rates(
    document: dict[str, Any], report: ValidationReport, notes: dict[str, str]
) -> None:
    """Set each sensor's ``rate_hz`` to the stream's measured rate (3 significant digits)."""
    for stats in report.topics:
        name = SENSOR_TABLES.get(Role(stats.role))
        if name is None or name not in document["sensors"] or not np.isfinite(stats.rate_hz):
            continue
        rate = float(f"{stats.rate_hz:.3g}")
        table = document["sensors"][name]
        if table.get("rate_hz") != rate:
            table["rate_hz"] = rate
        notes[f"sensors.{name}.rate_hz"] = f"Hz, measured on {stats.topic}"


def _applies(document: dict[str, Any], fix: ConfigFix) -> bool:
    """Whether ``fix`` names a table of ``document`` (a sensor it has)."""
    table: Any = document
    for name in fix.table.split(".")[:2]:
        if not isinstance(table, dict) or name not in table:
            return False
        table = table[name]
    return True


def _apply(
    document: dict[str, Any],
    fix: ConfigFix,
    notes: dict[str, str],
    table_notes: dict[str, list[str]],
) -> None:
    """Set ``fix.key = fix.value`` in ``fix.table`` of ``document``, and say so."""
    table = document
    for name in fix.table.split("."):
        table = table.setdefault(name, {})
    table[fix.key] = fix.value
    section = ".".join(fix.table.split(".")[:2])
    said = f"{fix.key} from the data (hydronav inspect)"
    if section.startswith("topics."):
        table_notes.setdefault(section, []).append(said)
    else:
        notes[fix.table] = said


def _measured_field(
    paths: Sequence[Path],
    config: Config,
    *,
    msg_dir: Path | None,
    document: dict[str, Any],
    notes: dict[str, str],
    advice: list[str],
) -> None:
    """``[sensors.magnetometer] field_n`` from the bag: |B| and the inclination of B below the
    horizontal, from the magnetometer against the accelerometer's gravity (medians)."""
    if "magnetometer" not in document["sensors"]:
        return
    try:
        data = read_mission(paths, config, msg_dir=msg_dir).data
    except BagError:
        return  # the failing findings are in the notes already
    if data.mag is None or len(data.mag) == 0 or len(data.imu) == 0:
        return
    sensors = config.sensors
    assert sensors.mag is not None
    m_b = data.mag.m_mag @ sensors.mag.mounting.R_b_s.T
    f_b = data.imu.f_imu @ sensors.imu.mounting.R_b_s.T
    nearest = np.clip(np.searchsorted(data.imu.t_ns, data.mag.t_ns), 0, len(data.imu) - 1)
    down_b = -f_b[nearest] / np.linalg.norm(f_b[nearest], axis=1, keepdims=True)
    magnitude = np.linalg.norm(m_b, axis=1)
    inclination = float(
        np.arcsin(np.clip(np.median(np.sum(m_b * down_b, axis=1) / magnitude), -1, 1))
    )
    field_nT = float(np.median(magnitude)) * 1e9
    north, down = field_nT * np.cos(inclination), field_nT * np.sin(inclination)
    document["sensors"]["magnetometer"]["field_n"] = {
        "value": [float(round(north)), 0.0, float(round(down))],
        "unit": "nT",
    }
    notes["sensors.magnetometer.field_n"] = (
        f"measured: |B| {field_nT:.0f} nT, inclination {np.rad2deg(inclination):.1f} deg; "
        "east: set the declination"
    )
    advice.append(
        "set the local magnetic declination in [sensors.magnetometer] field_n (east = "
        "|B_horizontal| sin D, north = |B_horizontal| cos D): the bag cannot show it, and "
        "heading is off by it until then"
    )


def _commented(tables: dict[str, Any], comments: list[str]) -> str:
    """The thruster tables as comment lines, ready to un-comment."""
    lines = [
        "# The thruster inputs, for the hydrodynamic model: un-comment them once [vehicle] and",
        "# its [[vehicle.thrusters]] (one per input, in order) describe your vehicle.",
        *(f"# {c}" for c in comments),
        *(f"# {line}" if line else "#" for line in dumps(tables).splitlines()),
    ]
    return "\n" + "\n".join(lines) + "\n"
