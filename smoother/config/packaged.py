"""The vehicle configurations shipped in ``data/vehicles/`` of the source tree."""

from __future__ import annotations

from pathlib import Path

from smoother.errors import ConfigError

VEHICLES_DIR = Path(__file__).resolve().parents[2] / "data" / "vehicles"


def packaged_vehicle_names() -> list[str]:
    """Names of the shipped vehicle configurations (file stems)."""
    return sorted(p.stem for p in VEHICLES_DIR.glob("*.toml"))


def packaged_vehicle_path(name: str) -> Path:
    """Path of the shipped configuration ``name`` (e.g. ``falcon``)."""
    path = VEHICLES_DIR / f"{name}.toml"
    if not path.is_file():
        known = ", ".join(packaged_vehicle_names()) or "none found"
        raise ConfigError(f"no packaged vehicle {name!r} in {VEHICLES_DIR} (known: {known})")
    return path
