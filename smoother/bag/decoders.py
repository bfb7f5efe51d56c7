"""Turn one topic's raw messages into columns: stamps and float values.

Two decoders give the same columns:

- :class:`FieldDecoder` deserialises each message with rosbags and reads the
  requested fields (any message type, including variable-length parts such as
  DVL beams or thruster arrays).
- :class:`FixedLayoutDecoder` reads the fields straight from the serialised
  bytes, without building message objects, for types that are a
  ``std_msgs/Header`` followed only by float64 values (``sensor_msgs/Imu``,
  ``MagneticField``, ``FluidPressure``, ``TwistWithCovarianceStamped``, ...).
  The layout comes from the bag's own definition of the type, so a bag whose
  definition differs from the standard one is still read correctly (or falls
  back to :class:`FieldDecoder` when the layout is not of that shape).

Byte layouts (both start the stamp at byte 4):
ROS 1: ``uint32 seq, uint32 sec, uint32 nsec, uint32 len, frame_id, float64...``
packed; the floats start at ``16 + len``.
CDR (ROS 2): ``4-byte encapsulation, int32 sec, uint32 nanosec, uint32 len,
frame_id + NUL (len bytes)``, then float64s aligned to 8 bytes from the end of
the encapsulation header: they start at ``4 + align8(12 + len)``.

Field paths are dotted attribute names, with ``[i]`` for an element of an
array or sequence: ``angular_velocity.x``, ``linear_acceleration_covariance[0]``,
``beams[2].distance``.
"""

from __future__ import annotations

import re
import struct
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from operator import attrgetter
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

from smoother.bag.columns import IntBuffer, RecordBuffer, RowBuffer
from smoother.errors import BagError

Int64Array = NDArray[np.int64]
FloatArray = NDArray[np.float64]

HEADER_TYPE = "std_msgs/msg/Header"
_PATH_RE = re.compile(r"^([a-z_][a-z0-9_]*(?:\.[a-z_][a-z0-9_]*)*)(?:\[(\d+)\])?$", re.IGNORECASE)
_SEGMENT_RE = re.compile(r"^([a-z_][a-z0-9_]*)(?:\[(\d+)\])?$", re.IGNORECASE)
_STRLEN = struct.Struct("<I")


@dataclass(frozen=True)
class Decoded:
    """One topic's columns in bag (log-time) order.

    ``log_ns``: receive time, ns. ``header_ns``: header stamp, ns (``None`` for a
    type without a header). ``values``: (N, W) float64, the requested fields in
    order followed by any variable-length extras.
    """

    log_ns: Int64Array
    header_ns: Int64Array | None
    values: FloatArray

    def __len__(self) -> int:
        return int(self.log_ns.shape[0])


class Decoder(ABC):
    """Accumulates one topic's messages; :meth:`feed` is called once per message."""

    @abstractmethod
    def feed(self, log_ns: int, raw: bytes) -> None:
        """Add one raw message received at ``log_ns``."""

    @abstractmethod
    def finish(self) -> Decoded:
        """The columns of all messages fed so far."""


def has_header(typestore: Typestore, msgtype: str) -> bool:
    """Whether ``msgtype`` starts with a ``std_msgs/Header header`` field."""
    fields = typestore.fielddefs[msgtype][1]
    return (
        bool(fields) and fields[0][0] == "header" and fields[0][1] == (Nodetype.NAME, HEADER_TYPE)
    )


def float_layout(typestore: Typestore, msgtype: str, *, ros2: bool) -> dict[str, int] | None:
    """Index (in float64 units) of every field after the header, or None if not all float64.

    Applies only to a type whose first field is the standard header and all of
    whose other leaves are float64 scalars or fixed float64 arrays.
    """
    if not has_header(typestore, msgtype) or not _standard_header(typestore, ros2=ros2):
        return None
    index: dict[str, int] = {}
    position = 0

    def walk(prefix: str, fields: Sequence[tuple[str, tuple[int, Any]]]) -> bool:
        nonlocal position
        for name, (kind, spec) in fields:
            path = f"{prefix}{name}"
            if kind == Nodetype.BASE and spec[0] == "float64":
                index[path] = position
                position += 1
            elif kind == Nodetype.ARRAY and spec[0] == (Nodetype.BASE, ("float64", 0)):
                for i in range(int(spec[1])):
                    index[f"{path}[{i}]"] = position + i
                position += int(spec[1])
            elif kind == Nodetype.NAME and spec in typestore.fielddefs:
                if not walk(f"{path}.", typestore.fielddefs[spec][1]):
                    return False
            else:
                return False
        return True

    fields = typestore.fielddefs[msgtype][1][1:]
    return index if walk("", fields) else None


def _standard_header(typestore: Typestore, *, ros2: bool) -> bool:
    header = [(n, k) for n, k in typestore.fielddefs[HEADER_TYPE][1]]
    stamp = ("stamp", (Nodetype.NAME, "builtin_interfaces/msg/Time"))
    frame = ("frame_id", (Nodetype.BASE, ("string", 0)))
    expected = [stamp, frame] if ros2 else [("seq", (Nodetype.BASE, ("uint32", 0))), stamp, frame]
    return header == expected


class FixedLayoutDecoder(Decoder):
    """Reads header stamp and float64 fields from the serialised bytes (see module doc)."""

    def __init__(self, topic: str, layout: dict[str, int], paths: Sequence[str], *, ros2: bool):
        missing = [p for p in paths if p not in layout]
        if missing:
            raise ValueError(f"fields {missing} are not in the layout")
        self.topic = topic
        self.ros2 = ros2
        self._tail_floats = max(layout.values()) + 1
        indices = [layout[p] for p in paths]
        self._first = min(indices)
        span = max(indices) - self._first + 1
        self._columns = np.array(indices, dtype=np.int64) - self._first
        self._lo = 8 * self._first
        self._hi = 8 * (self._first + span)
        sec = "<i4" if ros2 else "<u4"
        self._records = RecordBuffer(
            np.dtype([("head", "<u4"), ("sec", sec), ("nsec", "<u4"), ("values", "<f8", (span,))])
        )
        self._log = IntBuffer()
        self._rest = IntBuffer()

    def feed(self, log_ns: int, raw: bytes) -> None:
        """Add one message: stamp bytes and the float span, sliced without deserialising."""
        (length,) = _STRLEN.unpack_from(raw, 12)
        start = 4 + ((12 + length + 7) & ~7) if self.ros2 else 16 + length
        self._records.append(raw[:12] + raw[start + self._lo : start + self._hi])
        self._rest.append(len(raw) - start)
        self._log.append(log_ns)

    def finish(self) -> Decoded:
        """Columns; raises :class:`BagError` if any message does not have the layout."""
        try:
            records = self._records.finish()
        except ValueError as err:
            raise self._malformed() from err
        rest = self._rest.finish()
        tail = 8 * self._tail_floats
        # CDR may pad the end of a message to 4 or 8 bytes; ROS 1 never pads.
        bad = (rest < tail) | (rest >= tail + (8 if self.ros2 else 1))
        if self.ros2 and records.shape[0]:
            encapsulation = records["head"] & 0xFFFF
            bad |= encapsulation != 0x0100  # bytes 00 01: CDR little endian
        if np.any(bad):
            raise self._malformed()
        header_ns = records["sec"].astype(np.int64) * 1_000_000_000 + records["nsec"].astype(
            np.int64
        )
        values = np.ascontiguousarray(records["values"][:, self._columns], dtype=np.float64)
        return Decoded(log_ns=self._log.finish(), header_ns=header_ns, values=values)

    def _malformed(self) -> BagError:
        return BagError(
            f"topic {self.topic}: some messages are not laid out as their type definition "
            "says (damaged bag or wrong definition)"
        )


class FieldDecoder(Decoder):
    """Deserialises each message and reads the fields (and optional extras) from it."""

    def __init__(
        self,
        topic: str,
        deserialize: Callable[[bytes], Any],
        paths: Sequence[str],
        *,
        header: bool,
        extra: Callable[[Any], Sequence[float]] | None = None,
        extra_width: int = 0,
    ) -> None:
        self.topic = topic
        self._deserialize = deserialize
        self._get = compile_getter(paths)
        self._header = header
        self._stamp = attrgetter("header.stamp.sec", "header.stamp.nanosec")
        self._extra = extra
        self._rows = RowBuffer(len(paths) + extra_width)
        self._extra_width = extra_width
        self._log = IntBuffer()
        self._stamps = RowBuffer(2)

    def feed(self, log_ns: int, raw: bytes) -> None:
        """Deserialise one message and keep its fields."""
        msg = self._deserialize(raw)
        row = self._get(msg)
        if self._extra is not None:
            extra = tuple(self._extra(msg))
            if len(extra) != self._extra_width:
                raise ValueError(f"extra values of width {len(extra)} != {self._extra_width}")
            row = row + extra
        self._rows.append(row)
        if self._header:
            self._stamps.append(self._stamp(msg))
        self._log.append(log_ns)

    def finish(self) -> Decoded:
        """Columns of all messages."""
        values = self._rows.finish()
        header_ns: Int64Array | None = None
        if self._header:
            stamps = self._stamps.finish()
            header_ns = stamps[:, 0].astype(np.int64) * 1_000_000_000 + stamps[:, 1].astype(
                np.int64
            )
        return Decoded(log_ns=self._log.finish(), header_ns=header_ns, values=values)


def _element_getter(base: Callable[[Any], Any], element: int) -> Callable[[Any], Any]:
    def get(msg: Any) -> Any:
        return base(msg)[element]

    return get


def _chained(first: Callable[[Any], Any], then: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def get(msg: Any) -> Any:
        return then(first(msg))

    return get


def _path_getter(path: str) -> Callable[[Any], Any]:
    """The getter of one path: dotted names, each with an optional ``[i]`` element."""
    match = _PATH_RE.match(path)
    if match is not None:  # the common form: an index at most at the end
        base = attrgetter(match.group(1))
        return base if match.group(2) is None else _element_getter(base, int(match.group(2)))
    getter: Callable[[Any], Any] | None = None
    for segment in path.split("."):
        part = _SEGMENT_RE.match(segment)
        if part is None:
            raise ValueError(f"not a field path: {path!r}")
        step: Callable[[Any], Any] = attrgetter(part.group(1))
        if part.group(2) is not None:
            step = _element_getter(step, int(part.group(2)))
        getter = step if getter is None else _chained(getter, step)
    if getter is None:
        raise ValueError(f"not a field path: {path!r}")
    return getter


def compile_getter(paths: Sequence[str]) -> Callable[[Any], tuple[float, ...]]:
    """A function returning the values at ``paths`` of a message, as a tuple of floats."""
    getters = [_path_getter(path) for path in paths]
    if not getters:
        return lambda msg: ()

    def get(msg: Any) -> tuple[float, ...]:
        return tuple(float(g(msg)) for g in getters)

    return get
