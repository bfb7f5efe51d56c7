"""Checks on each converted stream, with a decision for every finding.

Applied after the time base (:mod:`smoother.bag.timebase`) and the adapter's
conversion, in this order:

1. order: stamps out of order are sorted (repair, stable); messages with the
   same stamp and the same values are exact duplicates (drop); the same stamp
   with different values keeps the first (drop).
2. non-finite values: IMU, magnetometer, depth and thruster samples with NaN
   or Inf are dropped; DVL reports are flagged invalid and kept.
3. physical limits (``[limits]``, :mod:`smoother.config.limits`): IMU,
   magnetometer, depth and thruster samples with a value no working sensor
   gives (an angular rate above the gyro range, a depth below the deepest
   ocean, ...) are dropped.
4. DVL sentinels: a component equal to +-32.768 (lost track), an exact
   (0, 0, 0) velocity (drivers after losing bottom lock), a speed above the
   ``dvl_speed`` limit, a covariance that is not finite and positive: flagged
   invalid.
5. plausibility of the whole stream: an IMU whose median specific force is not
   gravity (wrong unit) or points up in the body (wrong convention or
   mounting) fails; an axis repeatedly at its extreme value is reported
   saturated (keep); a magnetometer whose median field is not geomagnetic
   fails with the unit that fits; thruster inputs outside the vehicle's range
   are reported (keep).
6. statistics and gaps longer than :data:`GAP_PERIODS` nominal periods (keep).
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from smoother.bag.adapters.base import Conversion
from smoother.bag.findings import (
    MAX_LISTED_GAPS,
    Check,
    ConfigFix,
    Decision,
    Findings,
    Gap,
    TopicStats,
)
from smoother.config.limits import Limits, thruster_limit
from smoother.config.topics import IMU_UNITS
from smoother.config.units import UNITS, Quantity
from smoother.roles import Role
from smoother.streams import (
    AttitudeSamples,
    DepthSamples,
    DvlSamples,
    FinAngles,
    ImuSamples,
    MagSamples,
    ThrusterInputs,
    per_sample_fields,
)

Stream = (
    ImuSamples
    | MagSamples
    | DvlSamples
    | DepthSamples
    | ThrusterInputs
    | AttitudeSamples
    | FinAngles
)
S = TypeVar(
    "S",
    bound=ImuSamples
    | MagSamples
    | DvlSamples
    | DepthSamples
    | ThrusterInputs
    | AttitudeSamples
    | FinAngles,
)
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: A pause longer than this many nominal periods is a gap.
GAP_PERIODS = 3.0
#: Lost-track sentinel of many DVLs: -32768 mm/s.
DVL_SENTINEL = 32.768
#: Median |specific force| must lie within this range of g for an IMU in m/s^2.
GRAVITY_RATIO_RANGE = (0.7, 1.3)
#: Plausible median |field| of a magnetometer, T (geomagnetic field plus hard iron).
PLAUSIBLE_FIELD_T = (2e-6, 1e-3)
#: The Earth's field strength, T: a unit that puts the median here is the one to suggest.
GEOMAGNETIC_FIELD_T = (2e-5, 1.5e-4)
#: A value at an axis' extreme this many times is saturation.
SATURATION_REPEATS = 10


def take(samples: S, rows: NDArray[np.integer[Any]] | BoolArray) -> S:
    """The samples at ``rows`` (every array field indexed along its first axis)."""
    return dataclasses.replace(
        samples, **{name: getattr(samples, name)[rows] for name in per_sample_fields(samples)}
    )


def _values(samples: Stream) -> FloatArray:
    """All value fields of a sample stream flattened to (N, K) for comparisons."""
    n = len(samples)
    parts = []
    for name in per_sample_fields(samples):
        if name != "t_ns":
            values = np.asarray(getattr(samples, name), dtype=np.float64)
            parts.append(values.reshape(n, int(np.prod(values.shape[1:], dtype=np.int64))))
    return np.concatenate(parts, axis=1) if parts else np.empty((n, 0))


def order(samples: S, findings: Findings, *, role: str, topic: str) -> S:
    """Sorted by stamp with unique stamps (see module doc, step 1)."""
    t = samples.t_ns
    if t.size < 2:
        return samples
    steps = np.diff(t)
    if np.any(steps < 0):
        late = int((steps < 0).sum())
        findings.add(
            Check.OUT_OF_ORDER,
            Decision.REPAIR,
            f"topic {topic}: {late} messages are stamped earlier than the one before: sorted",
            role=role,
            topic=topic,
            count=late,
            t_ns=int(t[1:][steps < 0][0]),
        )
        samples = take(samples, np.argsort(t, kind="stable"))
        t = samples.t_ns
    same = np.flatnonzero(np.diff(t) == 0) + 1
    if same.size == 0:
        return samples
    values = _values(samples)
    a, b = values[same], values[same - 1]
    identical = np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=1)
    for mask, check, what in (
        (identical, Check.DUPLICATE, "exact duplicates of the message before"),
        (~identical, Check.CONFLICTING_STAMP, "stamped like the message before with other values"),
    ):
        count = int(mask.sum())
        if count:
            findings.add(
                check,
                Decision.DROP,
                f"topic {topic}: {count} messages are {what}: dropped (first kept)",
                role=role,
                topic=topic,
                count=count,
                t_ns=int(t[same[mask][0]]),
            )
    keep = np.ones(len(t), dtype=bool)
    keep[same] = False
    return take(samples, keep)


#: Samples of other sensors this long before the IMU's first or after its last sample are
#: kept (a sensor that starts a little earlier), ns; beyond it they are stamp outliers.
SPAN_MARGIN_NS = 1_000_000_000


def drop_outside_span(
    samples: S, findings: Findings, imu_span_ns: tuple[int, int], *, role: str, topic: str
) -> S:
    """Samples stamped within the IMU's span (+-:data:`SPAN_MARGIN_NS`): a stamp far outside
    it is damaged (a sensor cannot measure days before or after the mission), and no
    estimator could use it."""
    start, end = imu_span_ns[0] - SPAN_MARGIN_NS, imu_span_ns[1] + SPAN_MARGIN_NS
    inside = (samples.t_ns >= start) & (samples.t_ns <= end)
    outside = int((~inside).sum())
    if not outside:
        return samples
    findings.add(
        Check.STAMP_SPIKE,
        Decision.DROP,
        f"topic {topic}: {outside} samples stamped more than {SPAN_MARGIN_NS * 1e-9:g} s "
        "outside the IMU's time span (damaged stamps): dropped",
        role=role,
        topic=topic,
        count=outside,
        t_ns=int(samples.t_ns[~inside][0]),
    )
    return take(samples, inside)


def drop_non_finite(samples: S, findings: Findings, *, role: str, topic: str) -> S:
    """Samples without NaN/Inf values (IMU, magnetometer, depth, thrusters)."""
    finite = np.all(np.isfinite(_values(samples)), axis=1)
    bad = int((~finite).sum())
    if bad:
        findings.add(
            Check.NON_FINITE,
            Decision.DROP,
            f"topic {topic}: {bad} messages hold NaN or Inf values: dropped",
            role=role,
            topic=topic,
            count=bad,
            t_ns=int(samples.t_ns[~finite][0]),
        )
    return take(samples, finite)


def drop_implausible(samples: S, findings: Findings, conversion: Conversion, *, topic: str) -> S:
    """Samples whose values lie within the physical limits (module doc, step 3); DVL reports
    are checked by :func:`check_dvl` instead."""
    limits = conversion.limits
    tests: list[tuple[FloatArray, float, str]]
    if isinstance(samples, ImuSamples):
        role = Role.IMU
        tests = [
            (_max_abs(samples.omega_imu), limits.angular_rate, "an angular rate (rad/s)"),
            (_max_abs(samples.f_imu), limits.specific_force, "a specific force (m/s^2)"),
        ]
    elif isinstance(samples, MagSamples):
        role = Role.MAGNETOMETER
        tests = [(_max_abs(samples.m_mag), limits.magnetic_field, "a magnetic field (T)")]
    elif isinstance(samples, ThrusterInputs):
        role = Role.THRUSTERS
        limit = thruster_limit(limits, conversion.thruster_input_range)
        tests = [(_max_abs(samples.u), limit, "an input")]
    elif isinstance(samples, DepthSamples):
        role = Role.DEPTH
        low, high = limits.depth_m
        tests = [
            (-samples.depth, -low, "a height above the surface (m)"),
            (samples.depth, high, "a depth (m)"),
        ]
    else:
        return samples
    ok = np.ones(len(samples), dtype=bool)
    for value, limit, what in tests:
        bad = ok & ~(value <= limit)
        count = int(bad.sum())
        if count:
            findings.add(
                Check.IMPLAUSIBLE,
                Decision.DROP,
                f"topic {topic}: {count} samples with {what} beyond the limit {abs(limit):.4g} "
                f"(worst {float(value[bad][np.argmax(np.abs(value[bad]))]):.3g}; "
                "[limits] in the configuration): dropped",
                role=role.value,
                topic=topic,
                count=count,
                t_ns=int(samples.t_ns[bad][0]),
            )
            ok &= ~bad
    return samples if bool(ok.all()) else take(samples, ok)


def _max_abs(values: FloatArray) -> FloatArray:
    """``max_i |v_i|`` per row (no sum of squares that could overflow)."""
    flat = np.abs(values.reshape(values.shape[0], int(np.prod(values.shape[1:]))))
    return np.asarray(np.max(flat, axis=1, initial=0.0), dtype=np.float64)


def _norm(values: FloatArray) -> FloatArray:
    """Row norms of finite (N, 3) values, scaled so that no square overflows."""
    scale = _max_abs(values)
    safe = np.where(scale > 0.0, scale, 1.0)
    return np.asarray(scale * np.sqrt(np.sum((values / safe[:, None]) ** 2, axis=1)))


def check_dvl(samples: DvlSamples, findings: Findings, limits: Limits, *, topic: str) -> DvlSamples:
    """Flag non-finite, sentinel, zero and implausible reports invalid (kept in the stream)."""
    v = samples.v_dvl
    valid = samples.valid.copy()
    finite = np.all(np.isfinite(v), axis=1)
    # The norm only where every component is within the limit, so it cannot overflow.
    within = finite & (_max_abs(np.where(np.isfinite(v), v, 0.0)) <= limits.dvl_speed)
    speed = np.where(within, np.linalg.norm(np.where(within[:, None], v, 0.0), axis=1), np.inf)
    reasons = (
        (~finite, Check.NON_FINITE, "hold NaN or Inf velocities"),
        (
            np.any(np.isclose(np.abs(v), DVL_SENTINEL, rtol=0.0, atol=1e-6), axis=1),
            Check.DVL_SENTINEL,
            f"hold the lost-track value +-{DVL_SENTINEL}",
        ),
        (np.all(v == 0.0, axis=1), Check.DVL_ZERO, "are exactly (0, 0, 0) (lost bottom lock)"),
        (
            speed > limits.dvl_speed,
            Check.DVL_IMPLAUSIBLE,
            f"are faster than {limits.dvl_speed:g} m/s ([limits] dvl_speed)",
        ),
    )
    for mask, check, what in reasons:
        hit = mask & valid
        count = int(hit.sum())
        if count:
            findings.add(
                check,
                Decision.FLAG,
                f"topic {topic}: {count} reports {what}: kept with valid = False, never fused",
                role=Role.DVL.value,
                topic=topic,
                count=count,
                t_ns=int(samples.t_ns[hit][0]),
            )
            valid &= ~hit
    return _repair_dvl_covariance(
        dataclasses.replace(samples, valid=valid), findings, limits, topic
    )


def _repair_dvl_covariance(
    samples: DvlSamples, findings: Findings, limits: Limits, topic: str
) -> DvlSamples:
    """Covariances that are partly NaN, infinite, not positive on the diagonal or larger than
    the speed limit squared become "none given" (NaN: the configured DVL noise is used)."""
    cov = samples.cov_dvl
    given = ~np.all(np.isnan(cov), axis=(1, 2))
    variances = np.diagonal(cov, axis1=1, axis2=2)
    sane = np.all(np.isfinite(cov), axis=(1, 2)) & np.all(
        (variances > 0.0) & (variances <= limits.dvl_speed**2), axis=1
    )
    broken = given & ~sane
    count = int(broken.sum())
    if not count:
        return samples
    findings.add(
        Check.DVL_IMPLAUSIBLE,
        Decision.REPAIR,
        f"topic {topic}: {count} reports carry a covariance that is not finite, not positive "
        f"or above {limits.dvl_speed:g}^2 m^2/s^2: the configured DVL noise is used for them",
        role=Role.DVL.value,
        topic=topic,
        count=count,
        t_ns=int(samples.t_ns[broken][0]),
    )
    repaired = cov.copy()
    repaired[broken] = np.nan
    return dataclasses.replace(samples, cov_dvl=repaired)


def check_imu(
    samples: ImuSamples,
    findings: Findings,
    conversion: Conversion,
    *,
    topic: str,
    accel_unit: str = "m/s^2",
) -> None:
    """Gravity magnitude and direction, and saturation (see module doc, step 4).

    ``accel_unit`` is the configured ``[topics.imu] accel_unit``: a median
    |f| that is not gravity fails, naming the unit that would make it so.
    """
    if len(samples) == 0:
        return
    role = Role.IMU.value
    g = conversion.gravity
    norm = float(np.median(_norm(samples.f_imu)))
    low, high = GRAVITY_RATIO_RANGE
    if not low * g <= norm <= high * g:
        units = UNITS[Quantity.ACCELERATION]
        published = norm / units[accel_unit]  # the median as the driver publishes it
        fits = [u for u in IMU_UNITS["accel_unit"] if low * g <= published * units[u] <= high * g]
        hint = (
            f'set accel_unit = "{fits[0]}" in [topics.imu]'
            if fits
            else f"the driver does not publish {' or '.join(IMU_UNITS['accel_unit'])}"
        )
        findings.add(
            Check.IMPLAUSIBLE,
            Decision.FAIL,
            f"topic {topic}: median |linear_acceleration| is {norm:.3g} m/s^2 read as "
            f"{accel_unit}, not gravity ({g:g} m/s^2): {hint}",
            role=role,
            topic=topic,
            count=len(samples),
            fix=ConfigFix("topics.imu", "accel_unit", fits[0]) if fits else None,
        )
    else:
        plausible = _max_abs(samples.f_imu) <= conversion.limits.specific_force
        f_b_z = float(np.median(samples.f_imu[plausible] @ conversion.R_b_imu[2]))
        if f_b_z > 0.5 * g:
            findings.add(
                Check.UPSIDE_DOWN,
                Decision.FAIL,
                f"topic {topic}: gravity points up in the body (median f_z = {f_b_z:+.2f} "
                "m/s^2, FRD): check convention in [topics.imu] and the IMU mounting",
                role=role,
                topic=topic,
                count=len(samples),
            )
    for name, values, floor in (
        ("angular_velocity", samples.omega_imu, 2.0),
        ("linear_acceleration", samples.f_imu, 2.0 * g),
    ):
        extreme = np.max(np.abs(values), axis=0)
        for axis in range(3):
            at_extreme = int(np.sum(np.abs(values[:, axis]) == extreme[axis]))
            if extreme[axis] > floor and at_extreme >= SATURATION_REPEATS:
                findings.add(
                    Check.SATURATED,
                    Decision.KEEP,
                    f"topic {topic}: {name} axis {'xyz'[axis]} sits at +-{extreme[axis]:.4g} in "
                    f"{at_extreme} samples: the IMU saturates there (samples kept)",
                    role=role,
                    topic=topic,
                    count=at_extreme,
                )


def check_mag(samples: MagSamples, findings: Findings, *, topic: str, unit: str | None) -> None:
    """Fail when the median field is not geomagnetic, naming the unit that would fit."""
    if len(samples) == 0:
        return
    norm = float(np.median(_norm(samples.m_mag)))
    low, high = PLAUSIBLE_FIELD_T
    if low <= norm <= high:
        return
    units = UNITS[Quantity.MAGNETIC_FIELD]
    published = norm / units[unit or "T"]  # the median as the driver publishes it
    low_earth, high_earth = GEOMAGNETIC_FIELD_T
    fits = [u for u, f in units.items() if low_earth <= published * f <= high_earth]
    hint = f'set unit = "{fits[0]}" in [topics.magnetometer]' if fits else "check the driver's unit"
    findings.add(
        Check.IMPLAUSIBLE,
        Decision.FAIL,
        f"topic {topic}: median |magnetic_field| is {norm:.3g} T, not a geomagnetic field "
        f"(about 25-65 uT): {hint}",
        role=Role.MAGNETOMETER.value,
        topic=topic,
        count=len(samples),
        fix=ConfigFix("topics.magnetometer", "unit", fits[0]) if fits else None,
    )


def check_thrusters(
    samples: ThrusterInputs, findings: Findings, conversion: Conversion, *, topic: str
) -> None:
    """Report inputs outside the vehicle's input range (the model saturates them)."""
    if conversion.thruster_input_range is None or len(samples) == 0:
        return
    low, high = conversion.thruster_input_range
    outside = np.any((samples.u < low) | (samples.u > high), axis=1)
    count = int(outside.sum())
    if count:
        findings.add(
            Check.THRUSTER_RANGE,
            Decision.KEEP,
            f"topic {topic}: {count} samples have inputs outside the vehicle's range "
            f"[{low:g}, {high:g}]: check input_scale / the PWM map (samples kept)",
            role=Role.THRUSTERS.value,
            topic=topic,
            count=count,
            t_ns=int(samples.t_ns[outside][0]),
        )


def stream_stats(
    samples: Stream,
    findings: Findings,
    *,
    role: str,
    topic: str,
    msgtype: str,
    messages: int,
    nominal_rate_hz: float | None,
    stamp: str,
    latency_ns: float,
) -> TopicStats:
    """Rate, span and gaps of a validated stream; one ``gap`` finding when there are gaps."""
    t = samples.t_ns
    steps = np.diff(t)
    rate = 1e9 / float(np.median(steps)) if steps.size else float("nan")
    nominal = nominal_rate_hz if nominal_rate_hz is not None else rate
    gaps: list[Gap] = []
    gap_count = 0
    if steps.size and np.isfinite(nominal) and nominal > 0:
        threshold = GAP_PERIODS * 1e9 / nominal
        at = np.flatnonzero(steps > threshold)
        gap_count = int(at.size)
        longest = at[np.argsort(steps[at])[::-1][:MAX_LISTED_GAPS]]
        gaps = [Gap(int(t[k]), int(steps[k])) for k in longest]
        if gap_count:
            findings.add(
                Check.GAP,
                Decision.KEEP,
                f"topic {topic}: {gap_count} gaps longer than {GAP_PERIODS:g} periods at "
                f"{nominal:.3g} Hz, longest {gaps[0].duration_ns * 1e-9:.3f} s",
                role=role,
                topic=topic,
                count=gap_count,
                t_ns=int(t[at[0]]),
            )
    invalid = int((~samples.valid).sum()) if isinstance(samples, DvlSamples) else 0
    return TopicStats(
        role=role,
        topic=topic,
        msgtype=msgtype,
        messages=messages,
        samples=len(samples),
        invalid=invalid,
        t_start_ns=int(t[0]) if t.size else 0,
        t_end_ns=int(t[-1]) if t.size else 0,
        rate_hz=rate,
        nominal_rate_hz=nominal,
        stamp=stamp,
        latency_s=latency_ns * 1e-9,
        gap_count=gap_count,
        gaps=tuple(gaps),
    )
