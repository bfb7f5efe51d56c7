"""A whole batch run against the manifest: skip, retry, resume, force, overrides, locking."""

from __future__ import annotations

import csv
import fcntl
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from smoother.batch.job import JobFunction, MissionOutcome, MissionTask
from smoother.batch.run import LOCK_FILE, BatchResult, run_batch
from smoother.errors import OutputError
from tests.batch.conftest import write_bag
from tests.batch.fakes import fake_job


@dataclass
class InlineExecutor:
    """Runs tasks one after the other in this process; can simulate Ctrl-C after n missions."""

    interrupt_after: int | None = None
    ran: list[str] = field(default_factory=list)
    description: str = "inline"

    def run(self, job: JobFunction, tasks: Sequence[MissionTask], on_outcome) -> None:
        for task in tasks:
            if self.interrupt_after is not None and len(self.ran) == self.interrupt_after:
                raise KeyboardInterrupt
            self.ran.append(task.mission_id)
            on_outcome(job(task))


@dataclass
class RecordingProgress:
    plan: dict[str, object] = field(default_factory=dict)
    outcomes: list[MissionOutcome] = field(default_factory=list)

    def start(self, *, total: int, to_run: int, engine: str) -> None:
        self.plan = {"total": total, "to_run": to_run, "engine": engine}

    def advance(self, outcome: MissionOutcome) -> None:
        self.outcomes.append(outcome)


def _archive(root: Path) -> Path:
    write_bag(root / "2024" / "dive1.bag", b"dive one")
    write_bag(root / "2024" / "dive2_0.bag", b"dive two, part 0")
    write_bag(root / "2024" / "dive2_1.bag", b"dive two, part 1")
    write_bag(root / "2025" / "broken.bag", b"CORRUPT")
    return root


def _batch(root: Path, config: Path, out: Path, **kwargs) -> tuple[InlineExecutor, BatchResult]:
    executor = kwargs.pop("executor", InlineExecutor())
    result = run_batch(
        [root], config, out, executor=executor, estimator="fake", job=fake_job, **kwargs
    )
    return executor, result


def _summary(out: Path) -> dict[str, dict[str, str]]:
    with (out / "summary.csv").open() as handle:
        return {row["mission"]: row for row in csv.DictReader(handle)}


def test_first_run_then_nothing_then_only_what_changed(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    executor, result = _batch(root, config_path, out)
    assert sorted(executor.ran) == ["2024/dive1", "2024/dive2", "2025/broken"]
    assert (result.done, result.failed, result.skipped) == (2, 1, 0)
    rows = _summary(out)
    assert {k: r["status"] for k, r in rows.items()} == {
        "2024/dive1": "done", "2024/dive2": "done", "2025/broken": "failed",
    }  # fmt: skip
    assert "the bag is truncated" in rows["2025/broken"]["error"]
    assert rows["2024/dive1"]["final_position_sigma_m"] == "0.5000"
    assert (out / "2024__dive2" / "trajectory.tum").is_file()
    assert (out / "2025__broken" / "error.txt").is_file()
    index = (out / "index.html").read_text()
    assert 'href="2024__dive1/trajectory.tum"' in index and 'href="2025__broken/error.txt"' in index
    manifest = json.loads((out / "manifest.json").read_text())
    assert sorted(manifest["missions"]) == ["2024/dive1", "2024/dive2", "2025/broken"]
    assert [f["name"] for f in manifest["missions"]["2024/dive2"]["inputs"]] == [
        "2024/dive2_0.bag", "2024/dive2_1.bag",
    ]  # fmt: skip

    # second run: only the failed mission is retried, the manifest is otherwise unchanged
    before = manifest["missions"]["2024/dive1"]
    executor, result = _batch(root, config_path, out)
    assert executor.ran == ["2025/broken"]
    assert json.loads((out / "manifest.json").read_text())["missions"]["2024/dive1"] == before

    # fixed, then a new bag, then a changed part of a split bag: each time only that one runs
    write_bag(root / "2025" / "broken.bag", b"repaired")
    assert _batch(root, config_path, out)[0].ran == ["2025/broken"]
    assert _batch(root, config_path, out)[0].ran == []
    write_bag(root / "2025" / "new.bag", b"new mission")
    assert _batch(root, config_path, out)[0].ran == ["2025/new"]
    write_bag(root / "2024" / "dive2_1.bag", b"dive two, part 1, re-exported")
    assert _batch(root, config_path, out)[0].ran == ["2024/dive2"]
    assert set(_summary(out)) == {"2024/dive1", "2024/dive2", "2025/broken", "2025/new"}
    assert all(r["status"] == "done" for r in _summary(out).values())


def test_force_redoes_everything(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    _batch(root, config_path, out)
    executor, _ = _batch(root, config_path, out, force=True)
    assert sorted(executor.ran) == ["2024/dive1", "2024/dive2", "2025/broken"]


def test_a_deleted_output_folder_is_redone(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    _batch(root, config_path, out)
    (out / "2024__dive1" / "trajectory.tum").unlink()
    assert sorted(_batch(root, config_path, out)[0].ran) == ["2024/dive1", "2025/broken"]


def test_overrides_are_merged_and_their_changes_rerun(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    (root / "2024" / "dive1.hydronav.toml").write_text("[sensors.dvl]\nrate_hz = 4.0\n")
    _batch(root, config_path, out)
    effective = (out / "2024__dive1" / "config.toml").read_text()
    assert "rate_hz = 4.0" in effective
    assert "rate_hz = 4.0" not in (out / "2024__dive2" / "config.toml").read_text()
    (root / "2024" / "dive1.hydronav.toml").write_text("[sensors.dvl]\nrate_hz = 5.0\n")
    assert sorted(_batch(root, config_path, out)[0].ran) == ["2024/dive1", "2025/broken"]
    (root / "2024" / "hydronav.toml").write_text("[vehicle]\nname = 'Falcon 2'\n")
    assert sorted(_batch(root, config_path, out)[0].ran) == [
        "2024/dive1", "2024/dive2", "2025/broken",
    ]  # fmt: skip


def test_a_broken_override_fails_only_its_mission(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    _batch(root, config_path, out)
    (root / "2024" / "dive1.hydronav.toml").write_text("[vehicle]\nmass = -3\n")
    progress = RecordingProgress()
    executor, result = _batch(root, config_path, out, progress=progress)
    assert executor.ran == ["2025/broken"]  # dive2 is up to date, dive1 cannot run
    assert (result.failed, result.done, result.skipped) == (2, 0, 1)
    row = _summary(out)["2024/dive1"]
    assert row["status"] == "failed" and "vehicle.mass" in row["error"]
    assert [p.name for p in (out / "2024__dive1").iterdir()] == ["error.txt"]
    assert (out / "2024__dive1" / "error.txt").read_text().strip() == row["error"]
    assert progress.plan == {"total": 3, "to_run": 2, "engine": "inline"}
    assert [o.mission_id for o in progress.outcomes] == ["2024/dive1", "2025/broken"]


def test_interrupted_run_keeps_a_valid_manifest_and_resumes(
    tmp_path: Path, config_path: Path
) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        _batch(root, config_path, out, executor=InlineExecutor(interrupt_after=1))
    (first,) = json.loads((out / "manifest.json").read_text())["missions"]
    assert first == "2024/dive2"  # the largest mission runs first
    assert {k: r["status"] for k, r in _summary(out).items()} == {
        "2024/dive1": "pending", "2024/dive2": "done", "2025/broken": "pending",
    }  # fmt: skip
    assert sorted(_batch(root, config_path, out)[0].ran) == ["2024/dive1", "2025/broken"]


def test_stale_staging_folders_are_removed(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    (out / ".2024__dive1.partial-abc123").mkdir(parents=True)
    (out / ".2024__dive1.partial-abc123" / "trajectory.tum").write_text("half")
    _batch(root, config_path, out)
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [LOCK_FILE]


def test_one_run_per_output_folder(tmp_path: Path, config_path: Path) -> None:
    root, out = _archive(tmp_path / "archive"), tmp_path / "out"
    out.mkdir()
    with (out / LOCK_FILE).open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        with pytest.raises(OutputError, match="another hydronav batch run"):
            _batch(root, config_path, out)


def test_output_that_is_a_file_is_an_error(tmp_path: Path, config_path: Path) -> None:
    root = _archive(tmp_path / "archive")
    (tmp_path / "out").write_text("")
    with pytest.raises(OutputError, match="not a folder"):
        _batch(root, config_path, tmp_path / "out")
