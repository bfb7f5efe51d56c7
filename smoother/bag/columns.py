"""Growable columnar buffers filled one message at a time.

A message-level loop appends plain Python values (tuples of floats, ints,
byte records); they are moved into a preallocated numpy array a chunk at a
time, so no numpy object is created per message and memory stays within one
chunk of the final size. The array doubles when it is full.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import DTypeLike, NDArray

CHUNK_ROWS = 4096


class _Growable:
    """An array of rows that doubles its capacity when full."""

    def __init__(self, row_shape: tuple[int, ...], dtype: DTypeLike) -> None:
        self._data: NDArray[np.generic] = np.empty((CHUNK_ROWS, *row_shape), dtype=dtype)
        self._size = 0

    def extend(self, rows: NDArray[np.generic]) -> None:
        need = self._size + rows.shape[0]
        if need > self._data.shape[0]:
            capacity = max(need, 2 * self._data.shape[0])
            grown = np.empty((capacity, *self._data.shape[1:]), dtype=self._data.dtype)
            grown[: self._size] = self._data[: self._size]
            self._data = grown
        self._data[self._size : need] = rows
        self._size = need

    def view(self) -> NDArray[np.generic]:
        return self._data[: self._size]


class RowBuffer:
    """(N, width) float64 rows appended as Python sequences of numbers."""

    def __init__(self, width: int) -> None:
        self.width = width
        self._pending: list[Sequence[float]] = []
        self._rows = _Growable((width,), np.float64)

    def append(self, row: Sequence[float]) -> None:
        """Add one row of ``width`` numbers."""
        pending = self._pending
        pending.append(row)
        if len(pending) >= CHUNK_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            block = np.array(self._pending, dtype=np.float64).reshape(-1, self.width)
            self._rows.extend(block)
            self._pending = []

    def finish(self) -> NDArray[np.float64]:
        """All rows as one (N, width) array (a copy the caller owns)."""
        self._flush()
        return np.array(self._rows.view(), dtype=np.float64)


class IntBuffer:
    """A 1-D int64 column appended as Python ints (e.g. log times in ns)."""

    def __init__(self) -> None:
        self._pending: list[int] = []
        self._values = _Growable((), np.int64)

    def append(self, value: int) -> None:
        """Add one value."""
        pending = self._pending
        pending.append(value)
        if len(pending) >= CHUNK_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            self._values.extend(np.array(self._pending, dtype=np.int64))
            self._pending = []

    def finish(self) -> NDArray[np.int64]:
        """All values as one int64 array."""
        self._flush()
        return np.array(self._values.view(), dtype=np.int64)


class RecordBuffer:
    """Fixed-size binary records (``dtype.itemsize`` bytes each) appended as ``bytes``."""

    def __init__(self, dtype: np.dtype[np.void]) -> None:
        self.dtype = dtype
        self._pending: list[bytes] = []
        self._records = _Growable((), dtype)

    def append(self, record: bytes) -> None:
        """Add one record; its length is checked when the chunk is converted."""
        pending = self._pending
        pending.append(record)
        if len(pending) >= CHUNK_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            joined = b"".join(self._pending)
            if len(joined) != len(self._pending) * self.dtype.itemsize:
                raise ValueError("record of the wrong size")
            self._records.extend(np.frombuffer(joined, dtype=self.dtype))
            self._pending = []

    def finish(self) -> NDArray[np.void]:
        """All records as one structured array."""
        self._flush()
        return np.array(self._records.view(), dtype=self.dtype)
