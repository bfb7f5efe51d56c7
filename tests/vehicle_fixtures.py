"""The shipped vehicles as records, for tests (read from smoother/data/vehicles/*.toml)."""

from __future__ import annotations

from functools import cache

from smoother.config.loader import load_config
from smoother.config.model import Config, Vehicle
from smoother.config.packaged import packaged_vehicle_path


@cache
def falcon_config() -> Config:
    """smoother/data/vehicles/falcon.toml."""
    return load_config(packaged_vehicle_path("falcon"))


def falcon_vehicle() -> Vehicle:
    """The Falcon of smoother/data/vehicles/falcon.toml."""
    return falcon_config().vehicle


def bluerov2_vehicle() -> Vehicle:
    """The BlueROV2 Heavy of smoother/data/vehicles/bluerov2-heavy.toml."""
    return load_config(packaged_vehicle_path("bluerov2-heavy")).vehicle


FALCON_FORCE_COEFFICIENTS = falcon_vehicle().thrusters[0].force_coefficients
BLUEROV2_FORCE_COEFFICIENTS = bluerov2_vehicle().thrusters[0].force_coefficients
