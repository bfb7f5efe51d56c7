"""Read only the selected messages of chunked bags, through their message indexes.

ROS 1 bags and MCAP files store messages in chunks that mix all topics: a
chunk with one camera image and a hundred IMU messages is mostly image bytes.
rosbags reads every such chunk whole and, for MCAP, copies every record of it,
so camera data costs reading time even when only navigation topics are asked
for. Both formats index each message's position inside its chunk (ROS 1:
``IndexData(time, chunk_pos, offset)`` per connection; MCAP: a MessageIndex
record of ``(log_time, offset)`` per channel and chunk). This module uses those
indexes, already parsed by rosbags when the bag was opened:

- uncompressed chunks are memory-mapped, and only the pages holding selected
  messages are ever read from disk;
- compressed chunks (ROS 1 bz2/lz4, MCAP zstd/lz4) are decompressed once each
  (unavoidable) and only the selected records are sliced out of them.

Every record read through an index is checked against it: the record must be a
message that fits in its chunk, and its own log time must equal the index's (a
damaged index entry would otherwise move a message by days); a mismatch, like a
chunk that does not decompress, raises :class:`~smoother.errors.BagError`
naming the file and the chunk.

Messages come out in log-time order over all files, as rosbags' own
``AnyReader.messages`` gives them. Storages without such indexes (ROS 2 sqlite3,
whose query already skips other topics cheaply; unchunked MCAP) are read by
rosbags.

Record layouts used (format specifications):
ROS 1 message data record: ``uint32 header_len, header (fields "name=value"
with op=0x02), uint32 data_len, data``, at ``chunk data start + offset``.
MCAP MessageIndex (op 0x07): ``uint64 length, uint16 channel_id, uint32
records_length, (uint64 log_time, uint64 offset)*``; Message (op 0x05):
``uint64 length, uint16 channel_id, uint32 sequence, uint64 log_time, uint64
publish_time, data``, at ``chunk records start + offset``.
"""

from __future__ import annotations

import mmap
import struct
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from itertools import chain
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1.reader import decompressors as ros1_decompressors
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_mcap import decompress as mcap_decompress

from smoother.bag.reader import DAMAGE_ERRORS, BagSet, describe_damage
from smoother.errors import BagError

Int64Array = NDArray[np.int64]
Buffer = bytes | memoryview

_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_MCAP_INDEX_HEAD = struct.Struct("<BQHI")  # op, length, channel id, records length
_MCAP_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # op, length, channel, sequence, log, publish
_ROS1_OP_MESSAGE = b"op=\x02"
_ROS1_TIME = struct.Struct("<II")  # the message header's time field: sec, nsec
#: Errors of decompressing a damaged chunk (lz4 raises RuntimeError, bz2 OSError).
_DECOMPRESS_ERRORS: tuple[type[Exception], ...] = (*DAMAGE_ERRORS, RuntimeError, OSError)
#: Decompressed chunks kept per file (chunks are read in time order; a few cover overlaps).
_CHUNK_CACHE = 4


@dataclass
class _Source:
    """One file's selected messages: log times, and how to fetch each one."""

    log_ns: Int64Array
    chunk: Int64Array
    offset: Int64Array
    connection: list[Connection]
    connection_index: Int64Array
    read: Callable[[int, int, int], bytes]


def selected_messages(
    bags: BagSet, connections: Sequence[Connection]
) -> Iterator[tuple[Connection, int, bytes]]:
    """``(connection, log_ns, raw)`` of ``connections`` in log-time order (see module doc)."""
    sources: list[_Source] = []
    for reader in bags.reader.readers:
        owners = (reader, getattr(reader, "storage", None))
        mine = [c for c in connections if any(c.owner is o for o in owners)]
        found = _sources_of(reader, mine)
        if found is None:
            yield from bags.reader.messages(connections=connections)
            return
        sources.extend(found)
    yield from _merged(sources)


def _sources_of(reader: object, connections: list[Connection]) -> list[_Source] | None:
    """One source per file of ``reader``, or None when a file has no usable index."""
    if isinstance(reader, Ros1Reader):
        source = _ros1_source(reader, connections)
        return None if source is None else [source]
    if getattr(reader, "compression_mode", None):
        return None  # message- or file-compressed rosbag2: rosbags handles it
    storage = getattr(reader, "storage", None)
    storages = getattr(storage, "storages", [storage])
    if not all(isinstance(s, McapReader) and s.chunks for s in storages):
        return None
    sources = [_mcap_source(s, connections) for s in storages]
    return None if any(s is None for s in sources) else [s for s in sources if s is not None]


def _merged(sources: list[_Source]) -> Iterator[tuple[Connection, int, bytes]]:
    if not sources:
        return
    log = np.concatenate([s.log_ns for s in sources])
    file = np.concatenate([np.full(len(s.log_ns), i, np.int64) for i, s in enumerate(sources)])
    chunk = np.concatenate([s.chunk for s in sources])
    offset = np.concatenate([s.offset for s in sources])
    conn = np.concatenate([s.connection_index for s in sources])
    order = np.lexsort((offset, chunk, file, log))
    readers = [s.read for s in sources]
    connections = [s.connection for s in sources]
    for f, c, o, k, t in zip(
        file[order].tolist(),
        chunk[order].tolist(),
        offset[order].tolist(),
        conn[order].tolist(),
        log[order].tolist(),
        strict=True,
    ):
        yield connections[f][k], t, readers[f](c, o, t)


class _ChunkCache:
    """Chunk payloads by key: a memory-mapped view, or a decompressed copy (a few kept).

    ``where(key)`` names a chunk in messages (file and byte offset).
    """

    def __init__(self, load: Callable[[int], Buffer], where: Callable[[int], str]) -> None:
        self._load = load
        self.where = where
        self._chunks: OrderedDict[int, Buffer] = OrderedDict()
        self._last_key = -1
        self._last: Buffer = b""

    def get(self, key: int) -> Buffer:
        if key == self._last_key:
            return self._last
        chunk = self._chunks.get(key)
        if chunk is None:
            try:
                chunk = self._load(key)
            except _DECOMPRESS_ERRORS as err:
                raise BagError(f"{self.where(key)}: {describe_damage(err)}") from err
            self._chunks[key] = chunk
            if len(self._chunks) > _CHUNK_CACHE:
                self._chunks.popitem(last=False)
        else:
            self._chunks.move_to_end(key)
        self._last_key, self._last = key, chunk
        return chunk


def _map(bio: Any) -> mmap.mmap:
    return mmap.mmap(bio.fileno(), 0, access=mmap.ACCESS_READ)


def _ros1_source(reader: Ros1Reader, connections: list[Connection]) -> _Source | None:
    bio = getattr(reader, "bio", None)
    indexes = getattr(reader, "indexes", None)
    chunks = getattr(reader, "chunks", None)
    if bio is None or indexes is None or chunks is None:
        return None
    mapped = _map(bio)
    plain = ros1_decompressors["none"]
    parts = [
        np.fromiter(
            chain.from_iterable(indexes[c.id]), dtype=np.int64, count=3 * len(indexes[c.id])
        ).reshape(-1, 3)
        for c in connections
    ]
    entries = np.concatenate(parts) if parts else np.empty((0, 3), np.int64)
    which = (
        np.concatenate([np.full(len(p), i, np.int64) for i, p in enumerate(parts)])
        if parts
        else np.empty(0, np.int64)
    )

    def load(chunk_pos: int) -> Buffer:
        info = chunks[chunk_pos]
        view = memoryview(mapped)[info.datapos : info.datapos + info.datasize]
        if info.decompressor is plain:
            return view
        return bytes(info.decompressor(bytes(view)))

    cache = _ChunkCache(load, lambda pos: f"{reader.path}: the chunk at byte {pos}")

    def read(chunk_pos: int, offset: int, log_ns: int) -> bytes:
        data = cache.get(chunk_pos)
        try:
            while True:
                (header_len,) = _U32.unpack_from(data, offset)
                header = bytes(data[offset + 4 : offset + 4 + header_len])
                body = offset + 4 + header_len
                (data_len,) = _U32.unpack_from(data, body)
                if body + 4 + data_len > len(data):
                    raise _IndexMismatch("the message runs past the end of its chunk")
                if _ROS1_OP_MESSAGE in header:
                    if _ros1_time(header) != log_ns:
                        raise _IndexMismatch("its time differs from the index's")
                    return bytes(data[body + 4 : body + 4 + data_len])
                offset = body + 4 + data_len  # a connection record precedes the message
        except (struct.error, _IndexMismatch) as err:
            raise BagError(
                f"{cache.where(chunk_pos)}: the message the index puts at offset {offset} "
                f"does not match it ({err}): the file is damaged; re-index it with "
                "`rosbag reindex` or use another copy"
            ) from err

    return _Source(
        log_ns=entries[:, 0].copy(),
        chunk=entries[:, 1].copy(),
        offset=entries[:, 2].copy(),
        connection=list(connections),
        connection_index=which,
        read=read,
    )


def _mcap_source(reader: McapReader, connections: list[Connection]) -> _Source | None:
    if reader.bio is None:
        return None
    channel_of: dict[int, int] = {}
    for index, conn in enumerate(connections):
        for storage_conn in reader.connections:
            if storage_conn.topic == conn.topic and storage_conn.msgtype == conn.msgtype:
                channel_of[storage_conn.id] = index
    mapped = _map(reader.bio)
    pieces: list[bytes] = []
    counts: list[int] = []
    chunk_ids: list[int] = []
    which: list[int] = []
    for chunk_id, chunk in enumerate(reader.chunks):
        for channel, position in chunk.message_index_offsets.items():
            wanted = channel_of.get(channel)
            if wanted is None:
                continue
            op, _, _, size = _MCAP_INDEX_HEAD.unpack_from(mapped, position)
            if op != 0x07:
                return None
            start = position + _MCAP_INDEX_HEAD.size
            pieces.append(mapped[start : start + size])
            counts.append(size // 16)
            chunk_ids.append(chunk_id)
            which.append(wanted)
    pairs = np.frombuffer(b"".join(pieces), dtype="<u8").reshape(-1, 2).astype(np.int64)
    chunks = reader.chunks

    def load(chunk_id: int) -> Buffer:
        info = chunks[chunk_id]
        start = info.chunk_start_offset + 9 + 40 + len(info.compression)
        view = memoryview(mapped)[start : start + info.compressed_size]
        if not info.compression:
            return view
        (crc,) = _U32.unpack_from(mapped, info.chunk_start_offset + 9 + 24)
        return mcap_decompress(bytes(view), info.compression, info.uncompressed_size, crc)

    cache = _ChunkCache(
        load, lambda k: f"{reader.path}: the chunk at byte {chunks[k].chunk_start_offset}"
    )

    def read(chunk_id: int, offset: int, log_ns: int) -> bytes:
        data = cache.get(chunk_id)
        try:
            op, length, _, _, record_log_ns, _ = _MCAP_MESSAGE_HEAD.unpack_from(data, offset)
            if op != 0x05:
                raise _IndexMismatch(f"it is a record of op 0x{op:02x}, not a message")
            if length < 22 or offset + 9 + length > len(data):
                raise _IndexMismatch(f"its length {length} does not fit in the chunk")
            if record_log_ns != log_ns:
                raise _IndexMismatch(
                    f"its log time {record_log_ns} differs from the index's {log_ns}"
                )
        except (struct.error, _IndexMismatch) as err:
            raise BagError(
                f"{cache.where(chunk_id)}: the message the index puts at offset {offset} "
                f"does not match it ({err}): the file is damaged; use another copy or "
                "recover it with `mcap recover`"
            ) from err
        start = offset + _MCAP_MESSAGE_HEAD.size
        return bytes(data[start : start + length - 22])

    repeats = np.array(counts, dtype=np.int64)
    return _Source(
        log_ns=pairs[:, 0].copy(),
        chunk=np.repeat(np.array(chunk_ids, dtype=np.int64), repeats),
        offset=pairs[:, 1].copy(),
        connection=list(connections),
        connection_index=np.repeat(np.array(which, dtype=np.int64), repeats),
        read=read,
    )


class _IndexMismatch(Exception):  # noqa: N818 (internal: always turned into a BagError)
    """An indexed record is not what its index entry says."""


def _ros1_time(header: bytes) -> int:
    """The ``time`` field of a ROS 1 message record header, ns (-1 when absent)."""
    at = 0
    while at + 4 <= len(header):
        (length,) = _U32.unpack_from(header, at)
        name, _, value = header[at + 4 : at + 4 + length].partition(b"=")
        if name == b"time" and len(value) == _ROS1_TIME.size:
            sec, nsec = _ROS1_TIME.unpack(value)
            return int(sec) * 1_000_000_000 + int(nsec)
        at += 4 + length
    return -1
