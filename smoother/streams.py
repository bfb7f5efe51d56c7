"""Sensor and input streams: the contract between data sources and estimators.

Bag ingestion and the simulator both produce a :class:`SensorData`; every
estimator (EKFs, the smoother) consumes one. All arrays are columnar with
``int64`` nanosecond stamps (measurement time, i.e. header stamps after any
configured per-topic offset), strictly increasing per stream. Values are
already in hydronav conventions: each sensor's own frame with FRD-style axes
(the conversion from ROS FLU/ENU happened once, at the input edge), SI units.

The merged event order is that of the paper's section VI.B: all events in
time order; at equal stamps thruster inputs come first, then IMU,
magnetometer, depth, DVL and AHRS, so that a time update to ``t`` always uses the
input held over the interval before ``t``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

Int64Array = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Metadata key of a stream field that describes the whole stream, not one row per sample.
PER_STREAM = "per_stream"


def per_sample_fields(samples: Any) -> tuple[str, ...]:
    """The names of a stream record's fields with one row per sample."""
    return tuple(f.name for f in dataclasses.fields(samples) if not f.metadata.get(PER_STREAM))


@dataclass(frozen=True)
class ImuSamples:
    """Strapdown IMU samples in the IMU frame (paper eqs. 32, 33).

    ``f_imu``: specific force, m/s^2, ``R_imu_b (a_b - R_bn g_n + ...)``.
    ``omega_imu``: angular rate, rad/s, ``R_imu_b omega_b``.
    """

    t_ns: Int64Array
    f_imu: FloatArray
    omega_imu: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class MagSamples:
    """Magnetometer samples, tesla, in the magnetometer frame (paper eq. 34)."""

    t_ns: Int64Array
    m_mag: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class DvlSamples:
    """DVL bottom-track reports (paper eq. 35).

    ``v_dvl``: velocity over ground of the DVL, m/s, in the DVL frame
    (``R_dvl_b (v_b + omega_b x t_b_dvl)``). ``cov_dvl``: (N, 3, 3) covariance in
    the same frame, m^2/s^2, NaN where the source gave none. ``valid``: the
    report may be fused (the driver's validity flag and the input validation
    agree). ``altitude``: metres above the seabed, NaN if unknown.
    ``beam_ranges``: (N, B) slant ranges in metres, NaN if absent (B may be 0).
    ``beam_unit_dvl``: (B, 3) unit vectors of the beams in the DVL frame (FRD axes),
    when the messages carry them (else ``None``: the configuration's).
    """

    t_ns: Int64Array
    v_dvl: FloatArray
    cov_dvl: FloatArray
    valid: BoolArray
    altitude: FloatArray
    beam_ranges: FloatArray
    beam_unit_dvl: FloatArray | None = field(default=None, metadata={PER_STREAM: True})

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def in_outages(self, origin_ns: int, outages_s: Sequence[tuple[float, float]]) -> BoolArray:
        """Which reports lie in one of the windows ``(start, end)``, seconds from
        ``origin_ns``, both ends included (simulated DVL outages, ``--dvl-outage``)."""
        since_origin_s = (self.t_ns - origin_ns) * 1e-9
        inside = np.zeros(len(self), dtype=bool)
        for start_s, end_s in outages_s:
            inside |= (since_origin_s >= start_s) & (since_origin_s <= end_s)
        return inside


@dataclass(frozen=True)
class DepthSamples:
    """Depth of the pressure sensor below the surface, metres, positive down.

    Converted at the input edge from pressure as
    ``depth = (p - p_atm) / (rho g)`` with the configured water density.
    """

    t_ns: Int64Array
    depth: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class ThrusterInputs:
    """Thruster input commands, one column per configured thruster, in input units.

    The units are those of the vehicle configuration's force curves (e.g.
    percent for the Falcon); the vehicle model maps them to forces.
    """

    t_ns: Int64Array
    u: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


@dataclass(frozen=True)
class AttitudeSamples:
    """Attitude (or heading) reports of an AHRS: the orientation of its sensor frame ``s``.

    ``q_ns_wxyz`` (N, 4): rotation from the sensor frame (FRD-style axes) into local
    NED with true north (a magnetic reference already turned by the declination at
    ingestion). ``sigma_rad`` (N, 3): per-report sigmas (rad) of the rotation about the
    NED axes north, east, down (roll-, pitch- and yaw-like), NaN where the source gave
    none, infinite where the source does not measure it: a heading-only source (a
    compass heading topic) has infinite roll and pitch sigmas, and zero roll and pitch
    in ``q_ns_wxyz``.
    """

    t_ns: Int64Array
    q_ns_wxyz: FloatArray
    sigma_rad: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    @property
    def heading_only(self) -> bool:
        """Whether the source measures the heading alone (infinite roll and pitch sigmas)."""
        return bool(len(self) and np.all(np.isinf(self.sigma_rad[:, :2])))


@dataclass(frozen=True)
class FinAngles:
    """Control-surface deflections, one column per configured fin, rad (after each fin's
    input unit), held between samples like the thruster inputs."""

    t_ns: Int64Array
    angle: FloatArray

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


class EventKind(IntEnum):
    """Kinds of events in the merged stream; the value is the tie-break order."""

    THRUSTERS = 0
    IMU = 1
    MAG = 2
    DEPTH = 3
    DVL = 4
    AHRS = 5


@dataclass(frozen=True)
class EventStream:
    """All events of a :class:`SensorData`, time ordered (section VI.B).

    ``index[k]`` is the row of event ``k`` in the stream of kind ``kind[k]``.
    """

    t_ns: Int64Array
    kind: NDArray[np.int8]
    index: Int64Array

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])

    def __iter__(self) -> Iterator[tuple[int, EventKind, int]]:
        kinds = tuple(EventKind)
        for t, k, i in zip(
            self.t_ns.tolist(), self.kind.tolist(), self.index.tolist(), strict=True
        ):
            yield t, kinds[k], i


#: The streams that are events of :meth:`SensorData.events` (the fins are read held, at the
#: thruster inputs' instants, like a part of the input).
EventSamples = (
    ImuSamples | MagSamples | DvlSamples | DepthSamples | ThrusterInputs | AttitudeSamples
)


@dataclass(frozen=True)
class SensorData:
    """Everything an estimator may use from one mission.

    Streams other than the IMU may be absent (``None``); estimators say what
    they need. ``source`` names where the data came from (a bag path, or
    ``simulated``), for messages and reports.
    """

    imu: ImuSamples
    mag: MagSamples | None = None
    dvl: DvlSamples | None = None
    depth: DepthSamples | None = None
    thrusters: ThrusterInputs | None = None
    source: str = "unknown"
    notes: tuple[str, ...] = field(default=())
    ahrs: AttitudeSamples | None = None
    fins: FinAngles | None = None

    @property
    def t_start_ns(self) -> int:
        """First stamp of any stream."""
        return min(int(s.t_ns[0]) for s in self._streams().values() if len(s) > 0)

    @property
    def t_end_ns(self) -> int:
        """Last stamp of any stream."""
        return max(int(s.t_ns[-1]) for s in self._streams().values() if len(s) > 0)

    def _streams(
        self,
    ) -> dict[EventKind, EventSamples]:
        streams: dict[EventKind, EventSamples] = {EventKind.IMU: self.imu}
        if self.mag is not None:
            streams[EventKind.MAG] = self.mag
        if self.dvl is not None:
            streams[EventKind.DVL] = self.dvl
        if self.depth is not None:
            streams[EventKind.DEPTH] = self.depth
        if self.thrusters is not None:
            streams[EventKind.THRUSTERS] = self.thrusters
        if self.ahrs is not None:
            streams[EventKind.AHRS] = self.ahrs
        return streams

    def events(self) -> EventStream:
        """The merged, time-ordered event stream (ties broken by :class:`EventKind`)."""
        streams = self._streams()
        t = np.concatenate([s.t_ns for s in streams.values()]).astype(np.int64)
        kind = np.concatenate([np.full(len(s), int(k), dtype=np.int8) for k, s in streams.items()])
        index = np.concatenate([np.arange(len(s), dtype=np.int64) for s in streams.values()])
        order = np.lexsort((index, kind, t))
        return EventStream(t_ns=t[order], kind=kind[order], index=index[order])
