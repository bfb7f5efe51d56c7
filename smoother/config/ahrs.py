"""``[sensors.ahrs]``: an attitude and heading reference, and ``[sensors] heading_source``.

Keys of ``[sensors.ahrs]`` (all optional but ``rate_hz``):

- ``rate_hz`` (Hz); ``mounting``: the AHRS's sensor frame in the body (for the IMU's
  own orientation, the IMU's mounting);
- ``roll_pitch_noise``, ``heading_noise``: per-report sigmas ``{ sigma = 0.5, unit =
  "deg" }`` used where the message has no covariance (defaults 0.5 deg and 1 deg, an
  MTi-class AHRS);
- ``factor``: ``"heading"`` (default: the heading alone, roll and pitch from the IMU)
  or ``"attitude"`` (roll, pitch and heading);
- ``heading_bias`` (default false): estimate a constant offset of the AHRS's heading,
  with the prior sigma ``heading_bias_sigma`` (default ``{ sigma = 10, unit = "deg" }``).
  The offset is observable only against another absolute heading (a magnetometer):
  with one, the smoother fuses both.

``[sensors] heading_source``: ``"auto"`` (default: the magnetometer, else the AHRS,
else none), ``"magnetometer"``, ``"ahrs"`` or ``"none"``.

Without ``[sensors.ahrs]`` an IMU message that carries an orientation is still an
AHRS: :func:`default_ahrs` gives its spec (the IMU's rate and mounting, the default
sigmas).
"""

from __future__ import annotations

import math
from typing import Any

from smoother.config.model import AhrsFactor, AhrsSpec, HeadingSource, ImuSpec, Mounting
from smoother.config.tables import Table
from smoother.config.units import Quantity

DEFAULT_ROLL_PITCH_SIGMA = math.radians(0.5)
DEFAULT_HEADING_SIGMA = math.radians(1.0)
DEFAULT_HEADING_BIAS_SIGMA = math.radians(10.0)


def parse_heading_source(sensors: Table) -> HeadingSource:
    """``[sensors] heading_source`` (default ``auto``)."""
    choices = tuple(h.value for h in HeadingSource)
    return HeadingSource(sensors.choice("heading_source", choices, default="auto"))


def parse_ahrs(t: Table, mounting: Mounting) -> AhrsSpec:
    """The ``[sensors.ahrs]`` table; ``mounting`` is the one read from it."""

    def sigma(key: str, default: float) -> float:
        if not t.has(key):
            t.raw(key, None)
            return default
        value = t.noise(key, sigma=Quantity.ANGLE)
        if value <= 0.0:
            raise t.error(key, "must be a positive sigma")
        return value

    spec = AhrsSpec(
        rate_hz=t.number("rate_hz", unit="Hz", positive=True),
        mounting=mounting,
        roll_pitch_sigma=sigma("roll_pitch_noise", DEFAULT_ROLL_PITCH_SIGMA),
        heading_sigma=sigma("heading_noise", DEFAULT_HEADING_SIGMA),
        factor=AhrsFactor(
            t.choice("factor", tuple(f.value for f in AhrsFactor), default="heading")
        ),
        heading_bias=t.boolean("heading_bias", default=False),
        heading_bias_sigma=sigma("heading_bias_sigma", DEFAULT_HEADING_BIAS_SIGMA),
    )
    t.finish()
    return spec


def default_ahrs(imu: ImuSpec) -> AhrsSpec:
    """The spec of an IMU's own orientation when the configuration has no ``[sensors.ahrs]``."""
    return AhrsSpec(
        rate_hz=imu.rate_hz,
        mounting=imu.mounting,
        roll_pitch_sigma=DEFAULT_ROLL_PITCH_SIGMA,
        heading_sigma=DEFAULT_HEADING_SIGMA,
    )


def ahrs_to_toml(spec: AhrsSpec, mounting: dict[str, Any]) -> dict[str, Any]:
    """The ``[sensors.ahrs]`` table that :func:`parse_ahrs` reads back to ``spec``."""
    return {
        "rate_hz": spec.rate_hz,
        "mounting": mounting,
        "roll_pitch_noise": {"sigma": math.degrees(spec.roll_pitch_sigma), "unit": "deg"},
        "heading_noise": {"sigma": math.degrees(spec.heading_sigma), "unit": "deg"},
        "factor": spec.factor.value,
        "heading_bias": spec.heading_bias,
        "heading_bias_sigma": {"sigma": math.degrees(spec.heading_bias_sigma), "unit": "deg"},
    }
