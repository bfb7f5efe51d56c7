"""Fingerprints: what counts as a changed input or configuration."""

from __future__ import annotations

import os
from pathlib import Path

from smoother.batch.fingerprint import (
    EDGE_BYTES,
    FileFingerprint,
    config_hash,
    fingerprint_files,
    same_content,
)


def _print(path: Path) -> tuple[FileFingerprint, ...]:
    return fingerprint_files((path,), path.parent)


def _rewrite(path: Path, offset: int, value: bytes) -> None:
    data = bytearray(path.read_bytes())
    data[offset : offset + len(value)] = value
    path.write_bytes(bytes(data))


def test_changes_at_either_end_or_in_size_are_seen(tmp_path: Path) -> None:
    bag = tmp_path / "m.bag"
    size = 3 * EDGE_BYTES + 17
    bag.write_bytes(os.urandom(size))
    original = _print(bag)
    assert original[0].name == "m.bag" and original[0].size == size
    for offset in (0, EDGE_BYTES - 1, size - EDGE_BYTES, size - 1):
        before = bag.read_bytes()
        _rewrite(bag, offset, bytes([before[offset] ^ 0xFF]))
        assert not same_content(original, _print(bag)), offset
        bag.write_bytes(before)
    with bag.open("ab") as handle:
        handle.write(b"\0")
    assert not same_content(original, _print(bag))


def test_middle_of_a_large_file_and_mtime_are_not_compared(tmp_path: Path) -> None:
    """Documented choice: bag formats rewrite metadata at both ends on any change."""
    bag = tmp_path / "m.bag"
    bag.write_bytes(bytes(3 * EDGE_BYTES))
    original = _print(bag)
    _rewrite(bag, int(1.5 * EDGE_BYTES), b"\1")
    os.utime(bag, ns=(1, 1))
    changed = _print(bag)
    assert changed[0].mtime_ns == 1 != original[0].mtime_ns
    assert same_content(original, changed)


def test_small_files_are_hashed_whole(tmp_path: Path) -> None:
    bag = tmp_path / "m.bag"
    bag.write_bytes(bytes(2 * EDGE_BYTES))
    original = _print(bag)
    _rewrite(bag, EDGE_BYTES, b"\1")
    assert not same_content(original, _print(bag))


def test_names_relative_to_the_archive(tmp_path: Path) -> None:
    (tmp_path / "2024").mkdir()
    bag = tmp_path / "2024" / "m_0.bag"
    bag.write_bytes(b"abc")
    assert fingerprint_files((bag,), tmp_path)[0].name == "2024/m_0.bag"


def test_config_hash_follows_values_not_formatting() -> None:
    a = {"vehicle": {"mass": 1.0, "name": "x"}, "sensors": {"imu": {"rate_hz": 100}}}
    b = {"sensors": {"imu": {"rate_hz": 100}}, "vehicle": {"name": "x", "mass": 1.0}}
    c = {"vehicle": {"mass": 1.5, "name": "x"}, "sensors": {"imu": {"rate_hz": 100}}}
    assert config_hash(a) == config_hash(b) != config_hash(c)
    assert len(config_hash(a)) == 64
