"""The vehicle configurations shipped with hydronav, found as package data.

They live in ``smoother/data/vehicles/NAME.toml`` (beside them
``smoother/data/starter.toml``, the generic start of ``hydronav init``) and are found through
:mod:`importlib.resources`, so an installed wheel finds them from any working
directory just as a checkout does. pip installs wheels unpacked, so each is a
file on disk and :func:`packaged_vehicle_path` can hand out its path.
"""

from __future__ import annotations

from importlib.resources import files
from importlib.resources.abc import Traversable
from pathlib import Path

from smoother.errors import ConfigError

_SUFFIX = ".toml"


def _vehicles() -> Traversable:
    return files("smoother") / "data" / "vehicles"


def packaged_vehicle_names() -> list[str]:
    """Names of the shipped vehicle configurations (file stems, e.g. ``falcon``)."""
    return sorted(
        entry.name.removesuffix(_SUFFIX)
        for entry in _vehicles().iterdir()
        if entry.name.endswith(_SUFFIX) and entry.is_file()
    )


def packaged_vehicles_line() -> str:
    """The shipped vehicles as one phrase for help texts and messages."""
    return ", ".join(packaged_vehicle_names()) or "none installed"


def packaged_vehicle_path(name: str) -> Path:
    """Path of the shipped configuration ``name`` (e.g. ``falcon``)."""
    resource = _vehicles() / f"{name}{_SUFFIX}"
    if not resource.is_file():
        raise ConfigError(f"no packaged vehicle {name!r}: choose one of {packaged_vehicles_line()}")
    return Path(str(resource))


def starter_path() -> Path:
    """Path of ``smoother/data/starter.toml``: a generic vehicle and sensor defaults by class,
    every key explained (where ``hydronav init`` starts without a packaged vehicle)."""
    return Path(str(files("smoother") / "data" / "starter.toml"))


def config_or_vehicle(value: str | Path) -> Path:
    """The configuration file ``value``, or else the packaged vehicle of that name.

    A one-line :class:`ConfigError` names both readings when neither exists.
    """
    path = Path(value)
    if path.exists() or path.suffix == _SUFFIX or len(path.parts) > 1:
        return path
    if str(value) in packaged_vehicle_names():
        return packaged_vehicle_path(str(value))
    raise ConfigError(
        f"{value}: no such configuration file, and no packaged vehicle of that name "
        f"(packaged: {packaged_vehicles_line()})"
    )
