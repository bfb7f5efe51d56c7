"""Fixtures for the batch tests: a base configuration and a tiny fake archive."""

from __future__ import annotations

from pathlib import Path

import pytest

from smoother.batch.job import MissionTask
from smoother.config.loader import load_config
from smoother.config.packaged import packaged_vehicle_path


@pytest.fixture
def config_path() -> Path:
    return packaged_vehicle_path("falcon")


def write_bag(path: Path, content: bytes = b"fine mission data") -> Path:
    """A file that discovery takes for a bag (the fake reconstruction reads its bytes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(content)
    return path


def make_task(mission_id: str, out_dir: Path, bag: Path) -> MissionTask:
    return MissionTask(
        mission_id=mission_id,
        paths=(bag,),
        config=load_config(packaged_vehicle_path("falcon")),
        estimator="fake",
        output_dir=out_dir / mission_id,
    )
