"""The manifest: round trip, atomic rewrites, and the up-to-date rule."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from smoother.batch.fingerprint import FileFingerprint
from smoother.batch.job import MissionMetrics, Status
from smoother.batch.manifest import (
    MANIFEST_FILE,
    Manifest,
    MissionKey,
    MissionRecord,
    is_up_to_date,
)
from smoother.errors import OutputError

KEY = MissionKey(
    inputs=(FileFingerprint(name="a/m.bag", size=10, mtime_ns=5, digest="ab"),),
    config_hash="c0",
    estimator="isam2",
    hydronav_version="0.1.0",
)


def _record(status: Status = Status.DONE, key: MissionKey = KEY) -> MissionRecord:
    return MissionRecord(
        mission_id="a/m",
        folder="a__m",
        key=key,
        status=status,
        finished_utc="2025-01-01T00:00:00+00:00",
        elapsed_s=1.5,
        error=None if status is Status.DONE else "a/m.bag: truncated",
        error_type=None if status is Status.DONE else "BagError",
        metrics=MissionMetrics(10.0, 20.0, 0.5, None, 0.3) if status is Status.DONE else None,
        worker="host:1",
    )


def test_round_trip_and_every_put_leaves_a_valid_file(tmp_path: Path) -> None:
    manifest = Manifest.load(tmp_path)
    assert manifest.get("a/m") is None
    manifest.put(_record(Status.FAILED))
    json.loads((tmp_path / MANIFEST_FILE).read_text())
    manifest.put(_record())
    again = Manifest.load(tmp_path)
    assert again.get("a/m") == _record()
    assert not list(tmp_path.glob(".manifest.json.*"))  # no temporary left


def test_fresh_ignores_the_old_file(tmp_path: Path) -> None:
    Manifest.load(tmp_path).put(_record())
    assert Manifest.load(tmp_path, fresh=True).get("a/m") is None


@pytest.mark.parametrize("text", ["{", '{"format": 99, "missions": {}}', '{"format": 1}', "[]"])
def test_a_broken_manifest_is_one_clear_error(tmp_path: Path, text: str) -> None:
    (tmp_path / MANIFEST_FILE).write_text(text)
    with pytest.raises(OutputError, match=r"not a hydronav batch manifest.*--force"):
        Manifest.load(tmp_path)


def test_up_to_date_needs_done_same_key_and_outputs(tmp_path: Path) -> None:
    folder = tmp_path / "a__m"
    folder.mkdir()
    assert not is_up_to_date(_record(), KEY, folder)  # no trajectory yet
    (folder / "trajectory.tum").write_text("# t x y z qx qy qz qw\n")
    assert is_up_to_date(_record(), KEY, folder)
    assert not is_up_to_date(None, KEY, folder)
    assert not is_up_to_date(_record(Status.FAILED), KEY, folder)
    touched = dataclasses.replace(KEY.inputs[0], mtime_ns=99)
    assert is_up_to_date(_record(), dataclasses.replace(KEY, inputs=(touched,)), folder)
    for change in (
        {"inputs": (dataclasses.replace(KEY.inputs[0], digest="cd"),)},
        {"inputs": (dataclasses.replace(KEY.inputs[0], size=11),)},
        {"inputs": ()},
        {"config_hash": "c1"},
        {"estimator": "ekf-kinematic"},
        {"hydronav_version": "0.2.0"},
    ):
        assert not is_up_to_date(_record(), dataclasses.replace(KEY, **change), folder), change
