"""One mission: outputs on success, error.txt on failure, nothing half-written when interrupted."""

from __future__ import annotations

import copy
import functools
import tomllib
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from smoother.batch.job import Status, run_mission
from smoother.config.packaged import packaged_vehicle_path
from tests.batch.conftest import make_task, write_bag
from tests.batch.fakes import fake_job


def test_success_writes_outputs_and_the_effective_config(tmp_path: Path) -> None:
    task = make_task("m", tmp_path / "out", write_bag(tmp_path / "m.bag"))
    outcome = fake_job(task)
    assert outcome.status is Status.DONE and outcome.error is None
    assert outcome.metrics is not None
    assert outcome.metrics.final_position_sigma_m == 0.5
    assert outcome.metrics.mean_current_m_s == pytest.approx(0.5)
    folder = tmp_path / "out" / "m"
    assert (folder / "trajectory.tum").is_file()
    assert tomllib.loads((folder / "config.toml").read_text()) == task.config.raw
    assert not list((tmp_path / "out").glob(".*"))


def test_the_effective_config_keeps_the_base_configs_comments(tmp_path: Path) -> None:
    base = make_task("m", tmp_path / "out", write_bag(tmp_path / "m.bag"))
    raw: dict[str, Any] = copy.deepcopy(base.config.raw)
    raw["sensors"]["dvl"]["rate_hz"] = 9.0  # as a mission's override would
    template = packaged_vehicle_path("falcon").read_text(encoding="utf-8")
    task = replace(base, config=replace(base.config, raw=raw), config_template=template)
    fake_job(task)
    text = (tmp_path / "out" / "m" / "config.toml").read_text()
    assert tomllib.loads(text) == raw
    assert "# MTi-100 datasheet" in text
    assert "[sensors.dvl]\nrate_hz = 9.0\n" in text
    assert len(text.splitlines()) == len(template.splitlines())


def test_known_error_is_one_line_and_replaces_old_outputs(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "m.bag")
    task = make_task("m", tmp_path / "out", bag)
    fake_job(task)
    bag.write_bytes(b"CORRUPT")
    outcome = fake_job(task)
    assert outcome.status is Status.FAILED and outcome.error_type == "BagError"
    assert outcome.error == f"{bag}: the bag is truncated: copy it again from the vehicle"
    folder = tmp_path / "out" / "m"
    assert sorted(p.name for p in folder.iterdir()) == ["error.txt"]
    assert (folder / "error.txt").read_text().strip() == outcome.error


def test_unexpected_error_gives_type_message_and_traceback(tmp_path: Path) -> None:
    task = make_task("m", tmp_path / "out", write_bag(tmp_path / "m.bag", b"BUG"))
    outcome = fake_job(task)
    assert outcome.status is Status.FAILED
    assert outcome.error == "ValueError: an unexpected bug"
    assert outcome.error_type == "ValueError"
    text = (tmp_path / "out" / "m" / "error.txt").read_text()
    assert text.startswith("ValueError: an unexpected bug\n")
    assert "Traceback (most recent call last)" in text and "fake_reconstruct" in text


def _interrupted(paths, config, estimator, out_dir):
    (out_dir / "trajectory.tum").write_text("half")
    raise KeyboardInterrupt


def test_interrupt_leaves_the_previous_result_and_no_staging(tmp_path: Path) -> None:
    task = make_task("m", tmp_path / "out", write_bag(tmp_path / "m.bag"))
    fake_job(task)
    before = (tmp_path / "out" / "m" / "trajectory.tum").read_text()
    with pytest.raises(KeyboardInterrupt):
        run_mission(task, reconstruct=_interrupted)
    assert (tmp_path / "out" / "m" / "trajectory.tum").read_text() == before
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["m"]


def test_interrupted_first_attempt_leaves_nothing(tmp_path: Path) -> None:
    task = make_task("m", tmp_path / "out", write_bag(tmp_path / "m.bag"))
    with pytest.raises(KeyboardInterrupt):
        functools.partial(run_mission, reconstruct=_interrupted)(task)
    assert list((tmp_path / "out").iterdir()) == []
