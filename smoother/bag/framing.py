"""Record framing of a bag file checked before any library reads it.

Bag libraries trust the lengths, offsets and counts a file states: a damaged
length becomes a read of that many bytes (an MCAP length is 64 bits, so one
flipped byte asks for terabytes), a damaged chunk index a read at the wrong
place. This module walks the records of a file by their stated lengths,
reading only their fixed-size heads, and raises a one-line
:class:`~smoother.errors.BagError` naming the file, the byte offset and what is
damaged before anything is allocated:

- MCAP (specification v0): ``magic, record*, footer, magic``; a record is
  ``uint8 op, uint64 length, body``. Every record of the data and summary
  sections must fit in the file; a Chunk's ``compressed_size`` must fit in its
  record; a MessageIndex must hold whole ``(uint64 log_time, uint64 offset)``
  pairs; every ChunkIndex of the summary must describe a Chunk record that is
  there (same length, times, sizes and compression) and point at its
  MessageIndex records.
- ROS 1 (format 2.0): ``#ROSBAG V2.0\\n``, then records of ``uint32 header_len,
  header, uint32 data_len, data``; the records from the bag header's
  ``index_pos`` to the end (connections and chunk infos, which are read when
  the bag is opened) must fit in the file.

Files that do not start with the format's magic, or whose end is missing (a
truncated recording), are left to the library, whose own message says so.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from smoother.errors import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"
ROS1_MAGIC = b"#ROSBAG V2.0\n"
_MCAP_FOOTER_SIZE = 1 + 8 + 8 + 8 + 4 + len(MCAP_MAGIC)  # op, length, two offsets, crc, magic
_OP_HEAD = struct.Struct("<BQ")
_CHUNK_HEAD = struct.Struct("<QQQI")  # message start, message end, uncompressed size, crc
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_OP_CHUNK = 0x06
_OP_MESSAGE_INDEX = 0x07
_OP_CHUNK_INDEX = 0x08
_OP_FOOTER = 0x02


@dataclass(frozen=True)
class _Chunk:
    """What a Chunk record says about itself."""

    length: int
    start_ns: int
    end_ns: int
    uncompressed_size: int
    compression: str
    compressed_size: int


def check_framing(path: Path) -> None:
    """Check the record framing of the bag at ``path`` (a file or a ROS 2 folder)."""
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    for file in files:
        try:
            with file.open("rb") as handle:
                magic = handle.read(len(ROS1_MAGIC))
                size = file.stat().st_size
                if magic.startswith(MCAP_MAGIC):
                    _McapWalk(file, handle, size).check()
                elif magic == ROS1_MAGIC:
                    _check_ros1(file, handle, size)
        except OSError:
            return  # unreadable: the library's open names the cause


class _FramingError(Exception):
    """A framing problem at one byte offset (turned into a BagError with the file name)."""

    def __init__(self, offset: int, problem: str) -> None:
        super().__init__(f"byte {offset}: {problem}")


def _fail(path: Path, err: _FramingError) -> BagError:
    return BagError(f"{path}: the file is damaged at {err}: use another copy of the bag")


def _read(handle: BinaryIO, offset: int, size: int) -> bytes:
    handle.seek(offset)
    data = handle.read(size)
    if len(data) != size:
        raise _FramingError(offset, f"{size} bytes expected, the file ends after {len(data)}")
    return data


class _McapWalk:
    """One MCAP file walked record by record (see the module doc)."""

    def __init__(self, path: Path, handle: BinaryIO, size: int) -> None:
        self.path = path
        self.handle = handle
        self.size = size
        self.chunks: dict[int, _Chunk] = {}
        self.message_indexes: set[int] = set()

    def check(self) -> None:
        footer_at = self.size - _MCAP_FOOTER_SIZE
        if footer_at < len(MCAP_MAGIC):
            return
        footer = _read(self.handle, footer_at, _MCAP_FOOTER_SIZE)
        if footer[0] != _OP_FOOTER or not footer.endswith(MCAP_MAGIC):
            return  # truncated: rosbags reports the missing end magic
        (summary_at,) = _U64.unpack_from(footer, 9)
        try:
            end_of_data = summary_at if summary_at else footer_at
            if not len(MCAP_MAGIC) <= end_of_data <= footer_at:
                raise _FramingError(
                    footer_at + 9,
                    f"the footer's summary offset {summary_at} is "
                    f"outside the file ({self.size} bytes)",
                )
            self._walk(len(MCAP_MAGIC), end_of_data, data=True)
            if summary_at:
                self._walk(summary_at, footer_at, data=False)
        except _FramingError as err:
            raise _fail(self.path, err) from err

    def _walk(self, start: int, end: int, *, data: bool) -> None:
        at = start
        while at < end:
            op, length = _OP_HEAD.unpack(_read(self.handle, at, _OP_HEAD.size))
            body = at + _OP_HEAD.size
            if length > end - body:
                raise _FramingError(
                    at,
                    f"a record (op 0x{op:02x}) claims {length} bytes but only {end - body} "
                    f"remain before byte {end}",
                )
            try:
                if data and op == _OP_CHUNK:
                    self.chunks[at] = self._chunk(at, body, length)
                elif data and op == _OP_MESSAGE_INDEX:
                    self._message_index(at, body, length)
                elif not data and op == _OP_CHUNK_INDEX:
                    self._chunk_index(at, body, length)
            except struct.error as err:
                raise _FramingError(at, f"a record (op 0x{op:02x}) is cut short ({err})") from err
            at = body + length

    def _chunk(self, at: int, body: int, length: int) -> _Chunk:
        head = _read(self.handle, body, min(length, _CHUNK_HEAD.size + 4))
        start_ns, end_ns, uncompressed, _ = _CHUNK_HEAD.unpack_from(head)
        (name_length,) = _U32.unpack_from(head, _CHUNK_HEAD.size)
        fixed = _CHUNK_HEAD.size + 4 + name_length + 8
        if fixed > length:
            raise _FramingError(at, f"the chunk's compression name claims {name_length} bytes")
        rest = _read(self.handle, body + _CHUNK_HEAD.size + 4, name_length + 8)
        compression = rest[:name_length].decode("utf-8", errors="replace")
        (compressed,) = _U64.unpack_from(rest, name_length)
        if compressed > length - fixed:
            raise _FramingError(
                at, f"the chunk claims {compressed} compressed bytes in a {length}-byte record"
            )
        return _Chunk(length, start_ns, end_ns, uncompressed, compression, compressed)

    def _message_index(self, at: int, body: int, length: int) -> None:
        head = _read(self.handle, body, min(length, 6))
        (records,) = _U32.unpack_from(head, 2)
        if records > length - 6 or records % 16:
            raise _FramingError(
                at, f"a message index claims {records} bytes of (log time, offset) pairs"
            )
        self.message_indexes.add(at)

    def _chunk_index(self, at: int, body: int, length: int) -> None:
        record = _read(self.handle, body, length)
        start_ns, end_ns, chunk_at, chunk_length = struct.unpack_from("<QQQQ", record)
        (map_length,) = _U32.unpack_from(record, 32)
        offsets = record[36 : 36 + map_length]
        pos = 36 + map_length + 8
        (name_length,) = _U32.unpack_from(record, pos)
        compression = record[pos + 4 : pos + 4 + name_length].decode("utf-8", errors="replace")
        compressed, uncompressed = struct.unpack_from("<QQ", record, pos + 4 + name_length)
        chunk = self.chunks.get(chunk_at)
        stated = _Chunk(chunk_length - 9, start_ns, end_ns, uncompressed, compression, compressed)
        if chunk is None:
            raise _FramingError(
                at, f"a chunk index points at byte {chunk_at}, where no chunk starts"
            )
        if chunk != stated:
            fields = [
                f"{name} {getattr(stated, name)} != {getattr(chunk, name)}"
                for name in _Chunk.__dataclass_fields__
                if getattr(stated, name) != getattr(chunk, name)
            ]
            raise _FramingError(
                at,
                f"the chunk index of the chunk at byte {chunk_at} disagrees with the chunk "
                f"record ({', '.join(fields)})",
            )
        if len(offsets) != map_length or map_length % 10:
            raise _FramingError(at, "a chunk index's message index offsets are cut short")
        for k in range(0, map_length, 10):
            (index_at,) = _U64.unpack_from(offsets, k + 2)
            if index_at not in self.message_indexes:
                raise _FramingError(
                    at, f"a chunk index points at byte {index_at}, where no message index starts"
                )


def _check_ros1(path: Path, handle: BinaryIO, size: int) -> None:
    """The bag header and the index section (from ``index_pos`` on) fit in the file."""
    try:
        at = len(ROS1_MAGIC)
        header = _ros1_record(handle, at, size)
        index_at = _ros1_field(header, b"index_pos")
        if index_at is None:
            return  # not a bag header: rosbags names the problem
        (index_pos,) = _U64.unpack(index_at) if len(index_at) == 8 else (0,)
        if not at < index_pos < size:
            return  # unindexed or truncated: rosbags says to re-index
        at = index_pos
        while at < size:
            _ros1_record(handle, at, size)
            (header_length,) = _U32.unpack(_read(handle, at, 4))
            (data_length,) = _U32.unpack(_read(handle, at + 4 + header_length, 4))
            at += 8 + header_length + data_length
    except _FramingError as err:
        raise _fail(path, err) from err


def _ros1_record(handle: BinaryIO, at: int, size: int) -> bytes:
    """The header bytes of the ROS 1 record at ``at``, its lengths checked against the file."""
    (header_length,) = _U32.unpack(_read(handle, at, 4))
    if header_length > size - at - 8:
        raise _FramingError(at, f"a record header claims {header_length} bytes")
    header = _read(handle, at + 4, header_length)
    (data_length,) = _U32.unpack(_read(handle, at + 4 + header_length, 4))
    if data_length > size - at - 8 - header_length:
        raise _FramingError(at, f"a record claims {data_length} data bytes")
    return header


def _ros1_field(header: bytes, name: bytes) -> bytes | None:
    """The value of field ``name`` of a ROS 1 record header (``uint32 len, name=value``)."""
    at = 0
    while at + 4 <= len(header):
        (length,) = _U32.unpack_from(header, at)
        field = header[at + 4 : at + 4 + length]
        key, _, value = field.partition(b"=")
        if key == name:
            return value
        at += 4 + length
    return None
