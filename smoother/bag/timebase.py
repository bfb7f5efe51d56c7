"""Measurement time of each message: header stamps, checked against the log time.

The bag's log time is when the recorder received a message; the header stamp
is when the driver says it was measured. Header stamps are the time base,
unless the topic asks for log time (``stamp = "log"``) or has no header. The
header stamps are checked against the log time, whose steady progress is the
reference a driver's clock must follow:

1. zero stamps: a topic that is mostly zero-stamped falls back to log time
   (repair); a few zero stamps are dropped.
2. isolated header stamps more than :data:`CLOCK_STEP_NS` away from both
   neighbours' clock (compared through ``latency = log - header``) are dropped,
   and so are the first and last stamps when they are that far from the next
   one's clock.
3. a clock jump, a step of the latency by more than :data:`CLOCK_STEP_NS`
   where the header stamps themselves step abnormally, is repaired: later
   stamps are shifted so the latency stays continuous. A recorder stall (late
   log times that catch up, header steps normal) is not a jump.
4. a topic whose median latency differs from the IMU's by more than
   :data:`CLOCK_DISAGREEMENT_NS` stamps with another clock (e.g. the sensor's
   boot time): it uses its log times (repair).

Log times (``stamp = "log"``, header-less types, the repairs above) are the
recorder's clock: when that differs from the IMU's header clock by more than
:data:`CLOCK_DISAGREEMENT_NS` (median IMU latency), they are shifted onto the
IMU's clock (repair).

Then ``time_offset_s`` is added. Sorting and duplicates come afterwards
(:mod:`smoother.bag.validation`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.bag.decoders import Decoded
from smoother.bag.findings import Check, Decision, Findings
from smoother.config.model import TopicSpec
from smoother.errors import ConfigError
from smoother.roles import Stamp

Int64Array = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: A change of the log-minus-header latency larger than this is a clock step, ns.
CLOCK_STEP_NS = 1_000_000_000
#: Median latencies of two topics further apart than this mean different clocks, ns.
CLOCK_DISAGREEMENT_NS = 2_000_000_000


@dataclass(frozen=True)
class Timing:
    """Measurement times of the kept messages of one topic.

    ``keep``: which decoded messages are kept (in bag order); ``t_ns``: their
    measurement time (stamp + offset), ns; ``stamp``: the clock used;
    ``latency_ns``: median of log time minus header stamp (NaN with log time).
    """

    t_ns: Int64Array
    keep: BoolArray
    stamp: Stamp
    latency_ns: float


def resolve_time(
    decoded: Decoded,
    spec: TopicSpec,
    findings: Findings,
    *,
    topic: str,
    reference_latency_ns: float | None,
) -> Timing:
    """The measurement times of ``decoded`` (see the module doc for the rules)."""
    requested = spec.options.get("stamp")
    n = len(decoded)
    keep = np.ones(n, dtype=bool)
    log = decoded.log_ns
    add = _TopicFindings(findings, spec.role, topic)
    if decoded.header_ns is None:
        if requested == Stamp.HEADER.value:
            raise ConfigError(
                f'[topics.{spec.role}] stamp = "header" but topic {topic} has no header: '
                'use stamp = "log" (with time_offset_s for the driver latency)'
            )
        if requested is None:
            add(
                Check.LOG_TIME,
                Decision.KEEP,
                f"topic {topic} has no header: measurement time = log time + time_offset_s "
                f"({spec.time_offset_ns * 1e-9:+.3f} s)",
                n,
            )
        return _log_timing(log, keep, spec, reference_latency_ns, add)
    if requested == Stamp.LOG.value:
        return _log_timing(log, keep, spec, reference_latency_ns, add)

    header = decoded.header_ns.copy()
    zero = header <= 0
    if n and zero.sum() * 2 > n:
        add(
            Check.ZERO_STAMPS,
            Decision.REPAIR,
            f"topic {topic}: {int(zero.sum())} of {n} header stamps are zero: using log time "
            f'(to say so: stamp = "log" in [topics.{spec.role}], with time_offset_s for the '
            "driver latency)",
            int(zero.sum()),
        )
        return _log_timing(log, keep, spec, reference_latency_ns, add)
    if np.any(zero):
        add(
            Check.ZERO_STAMPS,
            Decision.DROP,
            f"topic {topic}: {int(zero.sum())} messages with a zero header stamp: dropped",
            int(zero.sum()),
            int(log[zero][0]),
        )
        keep &= ~zero

    index = np.flatnonzero(keep)
    spikes = _isolated_spikes(header[index], log[index])
    if np.any(spikes):
        add(
            Check.STAMP_SPIKE,
            Decision.DROP,
            f"topic {topic}: {int(spikes.sum())} header stamps jump more than "
            f"{CLOCK_STEP_NS * 1e-9:.0f} s away from their neighbours' clock and back: dropped",
            int(spikes.sum()),
            int(header[index[spikes]][0]),
        )
        keep[index[spikes]] = False
        index = index[~spikes]
    for step_at, shift in _clock_jumps(header[index], log[index]):
        add(
            Check.CLOCK_JUMP,
            Decision.REPAIR,
            f"topic {topic}: header clock jumps by {-shift * 1e-9:+.3f} s at message "
            f"{int(index[step_at])}: later stamps shifted by {shift * 1e-9:+.3f} s to follow "
            "the log time",
            int(len(index) - step_at),
            int(header[index[step_at]]),
        )
        header[index[step_at:]] += shift
    latency = log[index] - header[index]
    median_latency = float(np.median(latency)) if latency.size else float("nan")

    if (
        reference_latency_ns is not None
        and latency.size
        and abs(median_latency - reference_latency_ns) > CLOCK_DISAGREEMENT_NS
    ):
        behind_s = (median_latency - reference_latency_ns) * 1e-9
        add(
            Check.CLOCK_OFFSET,
            Decision.REPAIR,
            f"topic {topic}: header stamps run {abs(behind_s):.1f} s "
            f"{'behind' if behind_s > 0 else 'ahead of'} the IMU's clock (another clock, e.g. "
            f'the sensor\'s boot time): using log time (to say so: stamp = "log" in '
            f"[topics.{spec.role}])",
            int(keep.sum()),
        )
        return _log_timing(log, keep, spec, reference_latency_ns, add)
    return Timing(
        t_ns=header[keep] + spec.time_offset_ns,
        keep=keep,
        stamp=Stamp.HEADER,
        latency_ns=median_latency,
    )


def _log_timing(
    log: Int64Array,
    keep: BoolArray,
    spec: TopicSpec,
    reference_latency_ns: float | None,
    add: _TopicFindings,
) -> Timing:
    """Log time (+ offset), put on the IMU's clock when the recorder's clock is another one."""
    outliers = keep & _end_outliers(log, keep)
    if np.any(outliers):
        add(
            Check.STAMP_SPIKE,
            Decision.DROP,
            f"topic {add.topic}: {int(outliers.sum())} log times at the start or end lie more than "
            f"{CLOCK_STEP_NS * 1e-9:.0f} s away from the others (damaged): dropped",
            int(outliers.sum()),
            int(log[outliers][0]),
        )
        keep = keep & ~outliers
    shift = 0
    if reference_latency_ns is not None and abs(reference_latency_ns) > CLOCK_DISAGREEMENT_NS:
        shift = round(reference_latency_ns)
        add(
            Check.CLOCK_OFFSET,
            Decision.REPAIR,
            f"the recorder's clock differs from the IMU's by {shift * 1e-9:+.1f} s: log times "
            "shifted onto the IMU's clock",
            int(keep.sum()),
        )
    return Timing(
        t_ns=log[keep] - shift + spec.time_offset_ns,
        keep=keep,
        stamp=Stamp.LOG,
        latency_ns=float("nan"),
    )


def _isolated_spikes(header: Int64Array, log: Int64Array) -> BoolArray:
    """Single header stamps a clock step away from their neighbours (whose clocks agree).

    Compared through the latency ``log - header``, and only where the header
    itself steps abnormally: one late log time is a recorder delay, not a bad stamp.
    The first and the last stamp have one neighbour: they are spikes when they
    step away from it while the next two agree (a clock jump there would move a
    single stamp, which is no jump: it is dropped like a spike).
    """
    n = header.shape[0]
    spikes = np.zeros(n, dtype=bool)
    if n < 3:
        return spikes
    latency = log - header
    jump = np.abs(np.diff(latency)) > CLOCK_STEP_NS  # between k and k + 1
    header_step = np.diff(header)
    odd = np.abs(header_step - np.median(header_step)) > CLOCK_STEP_NS
    neighbours = np.abs(latency[2:] - latency[:-2]) <= CLOCK_STEP_NS
    spikes[1:-1] = jump[:-1] & jump[1:] & neighbours & odd[:-1]
    spikes[0] = jump[0] & odd[0] & ~jump[1]
    spikes[-1] = jump[-1] & odd[-1] & ~jump[-2]
    return spikes


def _end_outliers(t: Int64Array, keep: BoolArray) -> BoolArray:
    """The earliest and latest kept times when they step away from the rest by a clock step
    more than the median step (the next step inward being normal); as a mask over ``t``."""
    outliers = np.zeros(t.shape[0], dtype=bool)
    kept = np.flatnonzero(keep)
    if kept.shape[0] < 3:
        return outliers
    order = kept[np.argsort(t[kept], kind="stable")]
    step = np.diff(t[order])
    odd = np.abs(step - np.median(step)) > CLOCK_STEP_NS
    if odd[0] and not odd[1]:
        outliers[order[0]] = True
    if odd[-1] and not odd[-2]:
        outliers[order[-1]] = True
    return outliers


def _clock_jumps(header: Int64Array, log: Int64Array) -> list[tuple[int, int]]:
    """Header clock steps: (first message after the step, shift to add to its stamps).

    A step is a change of ``log - header`` by more than :data:`CLOCK_STEP_NS`
    where the header's own step is abnormal (differs from its median step by as
    much); a late log time with a normal header step is a recorder stall, not a
    jump. The shift keeps the latency continuous across the step.
    """
    if header.shape[0] < 2:
        return []
    latency_step = np.diff(log - header)
    header_step = np.diff(header)
    nominal = float(np.median(header_step))
    jumps = (np.abs(latency_step) > CLOCK_STEP_NS) & (np.abs(header_step - nominal) > CLOCK_STEP_NS)
    return [(int(k) + 1, int(latency_step[k])) for k in np.flatnonzero(jumps)]


class _TopicFindings:
    """Adds findings for one topic."""

    def __init__(self, findings: Findings, role: str, topic: str) -> None:
        self._findings = findings
        self._role = role
        self.topic = topic

    def __call__(
        self, check: Check, decision: Decision, message: str, count: int, t_ns: int | None = None
    ) -> None:
        self._findings.add(
            check, decision, message, role=self._role, topic=self.topic, count=count, t_ns=t_ns
        )
