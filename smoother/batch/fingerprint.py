"""Input and configuration fingerprints: has a mission changed since it was processed?

A file's fingerprint is its size, its modification time and a SHA-256
digest of its size plus its first and last MiB (the whole file when it is at
most 2 MiB). A mission is unchanged when its files have the same names, sizes
and digests; the modification time is recorded but not compared, so copying
an archive (new mtimes, same bytes) does not redo finished work.

Why the first and last MiB is enough for bags: every format hydronav reads
keeps file-level metadata at both ends that any rewrite changes (ROS 1: the
bag header record with the index position at the start, the index and chunk
info at the end; MCAP: header and the summary/footer with CRCs; SQLite: the
file change counter in the first page), and an appended or truncated file
changes size. A full hash costs a read of the whole archive on every run (see
docs/benchmarks.md, "Batch", for the measured rates).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smoother.errors import BagError

EDGE_BYTES = 1 << 20


@dataclass(frozen=True)
class FileFingerprint:
    """One input file: ``name`` relative to the archive folder, size (bytes), mtime (ns)."""

    name: str
    size: int
    mtime_ns: int
    digest: str

    def to_json(self) -> dict[str, Any]:
        """The manifest's record of this file."""
        return {
            "name": self.name,
            "size": self.size,
            "mtime_ns": self.mtime_ns,
            "digest": self.digest,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> FileFingerprint:
        """Inverse of :meth:`to_json`."""
        return cls(
            name=str(data["name"]),
            size=int(data["size"]),
            mtime_ns=int(data["mtime_ns"]),
            digest=str(data["digest"]),
        )


def edge_digest(path: Path, size: int) -> str:
    """SHA-256 hex of ``size`` (8 bytes, little endian) + first and last MiB of ``path``."""
    digest = hashlib.sha256(size.to_bytes(8, "little"))
    with path.open("rb") as handle:
        if size <= 2 * EDGE_BYTES:
            digest.update(handle.read())
        else:
            digest.update(handle.read(EDGE_BYTES))
            handle.seek(size - EDGE_BYTES)
            digest.update(handle.read(EDGE_BYTES))
    return digest.hexdigest()


def fingerprint_files(files: tuple[Path, ...], root: Path) -> tuple[FileFingerprint, ...]:
    """Fingerprints of a mission's ``files``, named relative to ``root``."""
    prints = []
    for path in files:
        try:
            stat = path.stat()
            digest = edge_digest(path, stat.st_size)
        except OSError as err:
            raise BagError(f"{path}: cannot read the bag file: {err.strerror}") from err
        prints.append(
            FileFingerprint(
                name=path.relative_to(root).as_posix(),
                size=stat.st_size,
                mtime_ns=stat.st_mtime_ns,
                digest=digest,
            )
        )
    return tuple(prints)


def same_content(a: tuple[FileFingerprint, ...], b: tuple[FileFingerprint, ...]) -> bool:
    """True when both describe the same files with the same sizes and digests."""
    return [(f.name, f.size, f.digest) for f in a] == [(f.name, f.size, f.digest) for f in b]


def config_hash(document: dict[str, Any]) -> str:
    """SHA-256 hex of a parsed TOML document in canonical JSON (sorted keys).

    Formatting and comments of the TOML files do not change it; any value does.
    TOML dates and times are hashed through their ISO text.
    """
    canonical = json.dumps(document, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()
