"""Stand-ins for the estimator, picklable for process pools and Dask (module-level).

A fake "bag" is a small file whose first bytes say what the fake reconstruction
does with it: ``CORRUPT`` raises a BagError, ``BUG`` a ValueError, ``CRASH`` kills
the worker process, ``SLOW`` sleeps 0.4 s first; anything else succeeds. The
trajectory it writes depends only on the bag bytes, so runs are reproducible.
"""

from __future__ import annotations

import functools
import hashlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from smoother.batch.job import MissionOutcome, MissionTask, Status, run_mission
from smoother.config.model import Config
from smoother.errors import BagError
from smoother.tum import write_tum


def fake_reconstruct(
    paths: tuple[Path, ...], config: Config, estimator: str, out_dir: Path
) -> dict[str, Any]:
    """Write a trajectory made from the bytes of ``paths``; misbehave as the bytes say."""
    content = b"".join(p.read_bytes() for p in paths if p.is_file())
    if content.startswith(b"CORRUPT"):
        raise BagError(f"{paths[0]}: the bag is truncated: copy it again from the vehicle")
    if content.startswith(b"BUG"):
        raise ValueError("an unexpected bug")
    if content.startswith(b"CRASH"):
        os._exit(11)
    if content.startswith(b"SLOW"):
        time.sleep(0.4)
    seed = int.from_bytes(hashlib.sha256(content).digest()[:4], "little")
    rng = np.random.default_rng(seed)
    n = 5
    t_ns = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 100_000_000
    p_n = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    write_tum(out_dir / "trajectory.tum", t_ns, p_n, q)
    (out_dir / "trajectory.csv").write_text(
        "t_ns,c_n_north [m/s],c_n_east [m/s],c_n_down [m/s]\n1,0.3,0.4,0\n2,0.3,0.4,0\n",
        encoding="utf-8",
    )
    return {
        "estimator": estimator,
        "duration_s": 0.4,
        "distance_m": float(np.sum(np.linalg.norm(np.diff(p_n[:, :2], axis=0), axis=1))),
        "dvl_availability": 0.0 if config.sensors.dvl is None else 1.0,
        "mean_current_m_s": 0.5,
        "final_position_sigma_m": 0.5,
    }


fake_job = functools.partial(run_mission, reconstruct=fake_reconstruct)


def raw_job(task: MissionTask) -> MissionOutcome:
    """A job that bypasses run_mission: raises for ids containing 'raise', dies for 'die'."""
    if "raise" in task.mission_id:
        raise RuntimeError(f"job raised for {task.mission_id}")
    if "die" in task.mission_id:
        os._exit(9)
    return MissionOutcome(
        mission_id=task.mission_id,
        status=Status.DONE,
        elapsed_s=0.0,
        error=None,
        error_type=None,
        metrics=None,
        worker=str(os.getpid()),
    )
