"""Which absolute heading an estimator uses: the magnetometer, an AHRS, both, or none.

``[sensors] heading_source`` (:class:`~smoother.config.model.HeadingSource`):

- ``auto`` (default): the magnetometer when it is switched on (``--no-mag`` turns it
  off) and has samples; else the AHRS (``[topics.ahrs]``, or the IMU message's own
  orientation); else none. An AHRS whose heading bias is estimated
  (``[sensors.ahrs] heading_bias``) is fused beside the magnetometer as well: its
  bias is the difference of the two headings, which nothing else observes.
- ``magnetometer``, ``ahrs``: that source only (none when it is missing);
- ``none``: yaw relative to the initial heading.

Both estimators take the choice from :func:`choose_heading`, and their summaries say
which source was used (``heading_source``).
"""

from __future__ import annotations

from dataclasses import dataclass

from smoother.config.ahrs import default_ahrs
from smoother.config.model import AhrsSpec, Config, HeadingSource
from smoother.streams import AttitudeSamples, MagSamples, SensorData

MAGNETOMETER = "magnetometer"
AHRS = "ahrs"
BOTH = "magnetometer+ahrs"
NONE = "none"


@dataclass(frozen=True)
class HeadingChoice:
    """The heading streams an estimator fuses (``None``: not used) and why.

    ``source``: ``magnetometer``, ``ahrs``, ``magnetometer+ahrs`` or ``none``;
    ``ahrs_spec``: the AHRS's configuration (its defaults for an IMU's own orientation
    without ``[sensors.ahrs]``); ``notes``: one line per decision.
    """

    source: str
    mag: MagSamples | None
    ahrs: AttitudeSamples | None
    ahrs_spec: AhrsSpec | None
    notes: tuple[str, ...]


def ahrs_spec_of(config: Config) -> AhrsSpec:
    """``[sensors.ahrs]``, or the defaults for the IMU's own orientation."""
    return (
        config.sensors.ahrs if config.sensors.ahrs is not None else default_ahrs(config.sensors.imu)
    )


def choose_heading(data: SensorData, config: Config, *, use_mag: bool = True) -> HeadingChoice:
    """The heading source of ``data`` under ``config`` (module docstring)."""
    wanted = config.sensors.heading_source
    mag_usable = (
        use_mag and data.mag is not None and len(data.mag) > 0 and config.sensors.mag is not None
    )
    ahrs_usable = data.ahrs is not None and len(data.ahrs) > 0
    spec = ahrs_spec_of(config) if ahrs_usable else None
    notes: list[str] = []
    use_mag_now = mag_usable and wanted in (HeadingSource.AUTO, HeadingSource.MAGNETOMETER)
    use_ahrs = ahrs_usable and (
        wanted is HeadingSource.AHRS
        or (wanted is HeadingSource.AUTO and (not use_mag_now or bool(spec and spec.heading_bias)))
    )
    if wanted is HeadingSource.MAGNETOMETER and not mag_usable:
        notes.append("heading_source = magnetometer, but no magnetometer data is used")
    if wanted is HeadingSource.AHRS and not ahrs_usable:
        notes.append("heading_source = ahrs, but the recording has no AHRS attitude")
    if use_mag_now and use_ahrs:
        source = BOTH
        notes.append(
            "heading: magnetometer, and the AHRS with its heading bias estimated against it"
        )
    elif use_mag_now:
        source = MAGNETOMETER
        if ahrs_usable:
            notes.append("heading: magnetometer (the AHRS attitude is not used)")
    elif use_ahrs:
        source = AHRS
        notes.append("heading: AHRS" + ("" if mag_usable else " (no magnetometer used)"))
        if spec is not None and spec.heading_bias:
            notes.append(
                "the AHRS heading bias has no other absolute heading to be seen against: it "
                "stays at its prior (0 with its sigma), which the yaw uncertainty carries"
            )
    else:
        source = NONE
        notes.append(
            "no heading source (magnetometer and AHRS off or absent): yaw is relative to the "
            "initial heading, which defines north of the output frame"
        )
    return HeadingChoice(
        source=source,
        mag=data.mag if use_mag_now else None,
        ahrs=data.ahrs if use_ahrs else None,
        ahrs_spec=spec if use_ahrs else None,
        notes=tuple(notes),
    )
