"""``OUT/manifest.json``: what was processed, from which inputs, how it went.

The manifest is one JSON document, rewritten atomically (temporary sibling +
rename) after every finished mission, so it is valid whenever the run stops::

    {"format": 1, "missions": {"<id>": {
        "folder": "...", "inputs": [{"name", "size", "mtime_ns", "digest"}, ...],
        "config_hash": "<sha256 of the effective configuration>",
        "estimator": "isam2", "hydronav_version": "0.1.0",
        "status": "done" | "failed", "finished_utc": "2025-...Z", "elapsed_s": 12.3,
        "error": null | "one line", "error_type": null | "BagError",
        "metrics": {...} | null, "worker": "host:pid"}}}

A mission is up to date (skipped on a re-run) when its record is ``done``, its
inputs have the same content (:func:`~smoother.batch.fingerprint.same_content`),
the effective configuration, estimator and hydronav version are the same, and
its output folder still holds a trajectory. Failed missions are always retried.
Records of missions no longer found stay in the manifest.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smoother.batch.fingerprint import FileFingerprint, same_content
from smoother.batch.job import TRAJECTORY_FILE, MissionMetrics, Status
from smoother.errors import OutputError
from smoother.output import write_text_atomic

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = 1


@dataclass(frozen=True)
class MissionKey:
    """What a mission's result depends on: inputs, effective configuration, estimator, version."""

    inputs: tuple[FileFingerprint, ...]
    config_hash: str
    estimator: str
    hydronav_version: str

    def matches(self, other: MissionKey) -> bool:
        """Same input content, configuration, estimator and version (mtimes may differ)."""
        return (
            same_content(self.inputs, other.inputs)
            and self.config_hash == other.config_hash
            and self.estimator == other.estimator
            and self.hydronav_version == other.hydronav_version
        )


@dataclass(frozen=True)
class MissionRecord:
    """One mission's entry in the manifest."""

    mission_id: str
    folder: str
    key: MissionKey
    status: Status
    finished_utc: str
    elapsed_s: float | None
    error: str | None
    error_type: str | None
    metrics: MissionMetrics | None
    worker: str

    def to_json(self) -> dict[str, Any]:
        """The JSON object stored under the mission's id."""
        return {
            "folder": self.folder,
            "inputs": [f.to_json() for f in self.key.inputs],
            "config_hash": self.key.config_hash,
            "estimator": self.key.estimator,
            "hydronav_version": self.key.hydronav_version,
            "status": self.status.value,
            "finished_utc": self.finished_utc,
            "elapsed_s": self.elapsed_s,
            "error": self.error,
            "error_type": self.error_type,
            "metrics": None if self.metrics is None else self.metrics.to_json(),
            "worker": self.worker,
        }

    @classmethod
    def from_json(cls, mission_id: str, data: dict[str, Any]) -> MissionRecord:
        """Inverse of :meth:`to_json`; KeyError/ValueError/TypeError on a malformed entry."""
        metrics = data["metrics"]
        return cls(
            mission_id=mission_id,
            folder=str(data["folder"]),
            key=MissionKey(
                inputs=tuple(FileFingerprint.from_json(f) for f in data["inputs"]),
                config_hash=str(data["config_hash"]),
                estimator=str(data["estimator"]),
                hydronav_version=str(data["hydronav_version"]),
            ),
            status=Status(data["status"]),
            finished_utc=str(data["finished_utc"]),
            elapsed_s=None if data["elapsed_s"] is None else float(data["elapsed_s"]),
            error=None if data["error"] is None else str(data["error"]),
            error_type=None if data["error_type"] is None else str(data["error_type"]),
            metrics=None if metrics is None else MissionMetrics.from_json(metrics),
            worker=str(data["worker"]),
        )


class Manifest:
    """The records of one output folder; :meth:`put` writes the file atomically."""

    def __init__(self, path: Path, records: dict[str, MissionRecord]) -> None:
        self.path = path
        self._records = dict(records)

    @classmethod
    def load(cls, out_dir: Path, *, fresh: bool = False) -> Manifest:
        """Read ``out_dir/manifest.json`` (none yet, or ``fresh``: start empty)."""
        path = out_dir / MANIFEST_FILE
        if fresh or not path.exists():
            return cls(path, {})
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
            if document.get("format") != MANIFEST_FORMAT:
                raise ValueError(f"format {document.get('format')!r}, expected {MANIFEST_FORMAT}")
            records = {
                mission_id: MissionRecord.from_json(mission_id, entry)
                for mission_id, entry in document["missions"].items()
            }
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
            raise OutputError(
                f"{path}: not a hydronav batch manifest ({err}): use another -o, "
                "or --force to redo every mission"
            ) from err
        return cls(path, records)

    def get(self, mission_id: str) -> MissionRecord | None:
        """The record of ``mission_id``, if any."""
        return self._records.get(mission_id)

    def put(self, record: MissionRecord) -> None:
        """Store ``record`` and rewrite the manifest file atomically."""
        self._records[record.mission_id] = record
        document = {
            "format": MANIFEST_FORMAT,
            "missions": {
                mission_id: self._records[mission_id].to_json()
                for mission_id in sorted(self._records)
            },
        }
        try:
            write_text_atomic(self.path, json.dumps(document, indent=1) + "\n")
        except OSError as err:
            raise OutputError(f"cannot write {self.path}: {err.strerror}") from err


def is_up_to_date(record: MissionRecord | None, key: MissionKey, folder: Path) -> bool:
    """Whether ``record`` is a finished result of exactly ``key`` whose outputs still exist."""
    return (
        record is not None
        and record.status is Status.DONE
        and record.key.matches(key)
        and (folder / TRAJECTORY_FILE).is_file()
    )
