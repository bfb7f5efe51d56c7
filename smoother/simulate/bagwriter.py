"""Writing the simulated recording as a ROS 1 bag or a ROS 2 bag (sqlite3 or mcap).

Messages arrive chunk by chunk and are written in log-time order: a message
whose log time lies beyond the current chunk's end (a DVL report still in
transit) waits for the next chunk, so memory stays bounded by one chunk.

Formats:
- ``ros1``: ``mission.bag``, ROS 1 Noetic types, uncompressed.
- ``ros2-sqlite3``: folder ``mission/``, rosbag2 version 9, sqlite3 storage,
  uncompressed (the simplest for other tools to read).
- ``ros2-mcap``: folder ``mission/``, rosbag2 version 9, mcap storage with
  zstd chunk compression (``CompressionMode.STORAGE``).

Nothing depends on the wall clock, so the same messages give the same bytes.
"""

from __future__ import annotations

import heapq
from pathlib import Path
from types import TracebackType

from rosbags.interfaces import Connection
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin

from smoother.errors import OutputError
from smoother.simulate.messages import MessageFactory
from smoother.simulate.options import BagFormat

__all__ = ["BagFormat", "BagSink"]


class BagSink:
    """A bag being written from chunks of serialised messages (a context manager)."""

    def __init__(self, path: Path, fmt: BagFormat, factory: MessageFactory) -> None:
        self.path = path
        self.format = fmt
        self._writer: Ros1Writer | Ros2Writer
        if fmt.is_ros1:
            self._writer = Ros1Writer(path)
        else:
            plugin = StoragePlugin.MCAP if fmt is BagFormat.ROS2_MCAP else StoragePlugin.SQLITE3
            self._writer = Ros2Writer(path, version=9, storage_plugin=plugin)
            if fmt is BagFormat.ROS2_MCAP:
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._factory = factory
        self._connections: list[Connection] = []
        self._pending: list[tuple[int, int, int, bytes]] = []
        self._order = 0
        self.counts = [0] * len(factory.topics)

    def __enter__(self) -> BagSink:
        try:
            self._writer.open()
        except OSError as err:
            raise OutputError(f"cannot create bag {self.path}: {err}") from err
        typestore = self._factory.typestore
        self._connections = [
            self._writer.add_connection(t.topic, t.msgtype, typestore=typestore)
            for t in self._factory.topics
        ]
        return self

    def write(self, messages: list[tuple[int, int, bytes]], *, until_ns: int | None) -> None:
        """Queue ``(log_ns, topic index, data)`` and write all queued messages before ``until_ns``.

        ``until_ns = None`` writes everything queued (the end of the recording).
        Ties in log time keep the order of arrival.
        """
        for log_ns, index, data in messages:
            heapq.heappush(self._pending, (log_ns, self._order, index, data))
            self._order += 1
        while self._pending and (until_ns is None or self._pending[0][0] < until_ns):
            log_ns, _, index, data = heapq.heappop(self._pending)
            self._writer.write(self._connections[index], log_ns, data)
            self.counts[index] += 1

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.write([], until_ns=None)
            self._writer.close()
        elif isinstance(self._writer, Ros2Writer):
            self._writer.abort()
        else:
            self._writer.close()
