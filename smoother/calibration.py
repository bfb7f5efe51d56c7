"""The model scales of an earlier mission's ``calibration.json``, as a starting point.

The smoother writes ``calibration.json`` (:mod:`smoother.graph.outputs`) with, per
calibrated model axis, an entry ``surge_model`` / ``sway_model`` holding
``drag_scale``, ``thrust_scale`` (dimensionless factors on the identified
drag and thrust of that axis, eq. 12) and their 1-sigma ``drag_scale_sigma``,
``thrust_scale_sigma`` (``null`` in the file, NaN in memory, when the
marginals were not computed).
:class:`ModelCalibration` is that content, checked: the workflow for a
mission without a DVL is to start its smoother from the scales a mission with
a DVL estimated (``hydronav reconstruct --calibration FILE``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smoother.errors import ConfigError

#: The model axes a calibration may hold, as named in ``calibration.json``.
AXES: tuple[str, ...] = ("surge", "sway")


@dataclass(frozen=True)
class AxisScales:
    """``(drag_scale, thrust_scale)`` of one model axis and their 1-sigma (``None``: unknown)."""

    scales: tuple[float, float]
    sigmas: tuple[float, float] | None

    def to_json(self) -> dict[str, Any]:
        """The entry as written into ``summary.json``."""
        return {
            "drag_scale": self.scales[0],
            "thrust_scale": self.scales[1],
            "drag_scale_sigma": None if self.sigmas is None else self.sigmas[0],
            "thrust_scale_sigma": None if self.sigmas is None else self.sigmas[1],
        }


@dataclass(frozen=True)
class ModelCalibration:
    """Model scales per axis (``axes``: name in :data:`AXES` -> scales) and where they came from."""

    source: str
    axes: Mapping[str, AxisScales]

    @classmethod
    def from_mapping(cls, content: Mapping[str, Any], *, source: str) -> ModelCalibration:
        """Parse a ``calibration.json``'s content; a ConfigError names ``source`` and the key."""
        axes: dict[str, AxisScales] = {}
        for axis in AXES:
            key = f"{axis}_model"
            entry = content.get(key)
            if entry is None:
                continue
            if not isinstance(entry, Mapping):
                raise ConfigError(f"{source}: {key} must be a table of scales, got {entry!r}")
            scales = (
                _number(entry, "drag_scale", source, key),
                _number(entry, "thrust_scale", source, key),
            )
            drag_sigma = _optional_number(entry, "drag_scale_sigma", source, key)
            thrust_sigma = _optional_number(entry, "thrust_scale_sigma", source, key)
            sigmas = (
                None if drag_sigma is None or thrust_sigma is None else (drag_sigma, thrust_sigma)
            )
            axes[axis] = AxisScales(scales=scales, sigmas=sigmas)
        if not axes:
            raise ConfigError(
                f"{source}: no surge_model or sway_model entry: use the calibration.json of a run "
                "with the DVL and the hydrodynamic model"
            )
        return cls(source=source, axes=axes)

    def to_json(self) -> dict[str, Any]:
        """The calibration as written into ``summary.json``."""
        return {"source": self.source, **{f"{a}_model": s.to_json() for a, s in self.axes.items()}}


def read_calibration(path: Path) -> ModelCalibration:
    """Read a ``calibration.json``; one-line ConfigError naming the file (and the key)."""
    path = Path(path)
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise ConfigError(f"cannot read the calibration {path}: {err.strerror}") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: not a JSON calibration file ({err})") from err
    if not isinstance(content, Mapping):
        raise ConfigError(f"{path}: a calibration.json holds one JSON object")
    return ModelCalibration.from_mapping(content, source=str(path))


def _number(entry: Mapping[str, Any], name: str, source: str, key: str) -> float:
    value = _optional_number(entry, name, source, key)
    if value is None:
        raise ConfigError(f"{source}: {key}.{name} is missing: give a positive number")
    return value


def _optional_number(entry: Mapping[str, Any], name: str, source: str, key: str) -> float | None:
    """The positive number ``entry[name]``; ``None`` when absent, null or NaN (not computed)."""
    value = entry.get(name)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{source}: {key}.{name} must be a positive number, got {value!r}")
    number = float(value)
    if not (math.isfinite(number) and number > 0.0):
        raise ConfigError(f"{source}: {key}.{name} must be a positive number, got {value!r}")
    return number
