"""A simulated archive end to end: five results and one clear failure, resumable, any engine.

Six missions of 30 s (lake-transect, realistic sensors): ROS 1, the same ROS 1
bag split in two parts, ROS 2 mcap, ROS 2 sqlite3, one without any DVL report
(the DVL topic is recorded but empty, the whole mission is a DVL outage) and
one truncated ROS 1 bag. Estimator ekf-kinematic (the cheapest).
"""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import pytest
from click.testing import CliRunner
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1 import Writer as Ros1Writer

from smoother.batch.executors import DaskExecutor
from smoother.batch.run import run_batch
from smoother.cli import main
from smoother.simulate.bagwriter import BagFormat
from smoother.simulate.recording import write_mission

pytestmark = pytest.mark.slow

DURATION_S = 30.0
ESTIMATOR = "ekf-kinematic"
GOOD = ["2024/dive-01", "2024/dive-01-split", "2024/dive-02", "2025/dive-04", "2025/no-dvl"]


def split_ros1(source: Path, parts: list[Path]) -> None:
    """Write the messages of ``source`` into ``parts`` (equal time slices, all connections)."""
    with Ros1Reader(source) as reader:
        span = reader.end_time - reader.start_time
        bounds = [reader.start_time + span * (i + 1) // len(parts) for i in range(len(parts))]
        writers = [Ros1Writer(p) for p in parts]
        for writer in writers:
            writer.open()
        try:
            out = [
                {
                    c.id: w.add_connection(
                        c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest
                    )
                    for c in reader.connections
                }
                for w in writers
            ]
            for connection, stamp, data in reader.messages():
                k = next(i for i, b in enumerate(bounds) if stamp <= b)
                writers[k].write(out[k][connection.id], stamp, data)
        finally:
            for writer in writers:
                writer.close()


@dataclass(frozen=True)
class Archive:
    root: Path
    config: Path


@pytest.fixture(scope="module")
def archive(tmp_path_factory: pytest.TempPathFactory) -> Archive:
    root = tmp_path_factory.mktemp("archive") / "archive"
    sims = tmp_path_factory.mktemp("simulations")
    for name, seed, fmt, outages in (
        ("2024/dive-01", 1, BagFormat.ROS1, ()),
        ("2024/dive-02", 2, BagFormat.ROS2_MCAP, ()),
        ("2025/dive-04", 3, BagFormat.ROS2_SQLITE3, ()),
        ("2025/no-dvl", 4, BagFormat.ROS2_MCAP, ((0.0, DURATION_S),)),
    ):
        write_mission(
            sims / name,
            "lake-transect",
            seed=seed,
            duration_s=DURATION_S,
            bag_format=fmt,
            dvl_outages_s=outages,
        )
        bag = fmt.bag_name()
        (root / name).mkdir(parents=True)
        copy = shutil.copytree if (sims / name / bag).is_dir() else shutil.copy2
        copy(sims / name / bag, root / name / bag)
    whole = root / "2024" / "dive-01" / "mission.bag"
    (root / "2024" / "dive-01-split").mkdir()
    split_ros1(whole, [root / "2024" / "dive-01-split" / f"mission_{i}.bag" for i in range(2)])
    (root / "2025" / "corrupt").mkdir()
    data = whole.read_bytes()
    (root / "2025" / "corrupt" / "mission.bag").write_bytes(data[: len(data) // 2])
    return Archive(root=root, config=sims / "2024" / "dive-01" / "config.toml")


def _summary(out: Path) -> dict[str, dict[str, str]]:
    with (out / "summary.csv").open() as handle:
        return {row["mission"].removesuffix("/mission"): row for row in csv.DictReader(handle)}


def _cli(archive: Archive, out: Path, *extra: str) -> tuple[int, str]:
    args = ["batch", str(archive.root), "--config", str(archive.config), "-o", str(out)]
    result = CliRunner().invoke(main, [*args, "--estimator", ESTIMATOR, "-q", *extra])
    return result.exit_code, result.stderr


@pytest.fixture(scope="module")
def pool_out(archive: Archive, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pool") / "out"
    code, stderr = _cli(archive, out, "--workers", "2")
    assert code == 1, stderr  # one mission failed
    assert "6 missions: 5 done, 1 failed, 0 up to date" in stderr
    return out


def test_five_results_and_one_clear_failure(archive: Archive, pool_out: Path) -> None:
    rows = _summary(pool_out)
    assert sorted(rows) == sorted([*GOOD, "2025/corrupt"])
    assert all(rows[m]["status"] == "done" for m in GOOD)
    bad = rows["2025/corrupt"]
    assert bad["status"] == "failed"
    assert bad["error"].startswith(f"{archive.root / '2025' / 'corrupt' / 'mission.bag'}: ")
    assert "truncated" in bad["error"]
    assert "\n" not in bad["error"] and "Traceback" not in bad["error"]
    error_txt = (pool_out / "2025__corrupt__mission" / "error.txt").read_text()
    assert error_txt.strip() == bad["error"]
    for mission in GOOD:
        row = rows[mission]
        assert float(row["duration_s"]) == pytest.approx(DURATION_S, abs=0.5)
        assert float(row["distance_m"]) > 1.0
        assert float(row["final_position_sigma_m"]) > 0.0
    assert float(rows["2024/dive-01"]["dvl_availability"]) > 0.8
    assert rows["2025/no-dvl"]["dvl_availability"] in ("", "0.0000")
    # the split bag is read as one mission: the same trajectory as the whole bag
    whole = (pool_out / "2024__dive-01__mission" / "trajectory.tum").read_bytes()
    split = (pool_out / "2024__dive-01-split__mission" / "trajectory.tum").read_bytes()
    assert whole == split
    index = (pool_out / "index.html").read_text()
    assert index.count("trajectory.tum</a>") == 5 and "error.txt</a>" in index
    assert index.count("report</a>") == 5  # every finished mission has its report.html


def test_second_run_does_no_work_and_a_new_bag_runs_alone(
    archive: Archive, pool_out: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    shutil.copytree(pool_out, out)
    manifest = (out / "manifest.json").read_text()
    code, stderr = _cli(archive, out)
    assert "6 missions: 0 done, 1 failed, 5 up to date" in stderr, stderr
    assert code == 1
    after = json.loads((out / "manifest.json").read_text())["missions"]
    before = json.loads(manifest)["missions"]
    assert {k: v for k, v in after.items() if k in GOOD} == {
        k: v for k, v in before.items() if k in GOOD
    }

    added = archive.root / "2026" / "dive-05"
    shutil.copytree(archive.root / "2024" / "dive-02", added)
    try:
        (archive.root / "2025" / "corrupt" / "mission.bag").rename(tmp_path / "corrupt.bag")
        code, stderr = _cli(archive, out)
    finally:
        (tmp_path / "corrupt.bag").rename(archive.root / "2025" / "corrupt" / "mission.bag")
        shutil.rmtree(added)
    assert code == 0, stderr
    assert "6 missions: 1 done, 0 failed, 5 up to date" in stderr
    new = json.loads((out / "manifest.json").read_text())["missions"]
    assert {k: v for k, v in new.items() if k in GOOD} == {
        k: v for k, v in before.items() if k in GOOD
    }
    assert new["2026/dive-05/mission"]["status"] == "done"
    assert (out / "2026__dive-05__mission" / "trajectory.tum").read_bytes() == (
        out / "2024__dive-02__mission" / "trajectory.tum"
    ).read_bytes()


def test_dask_gives_byte_identical_trajectories(
    archive: Archive, pool_out: Path, tmp_path: Path
) -> None:
    subset = tmp_path / "subset"
    for name in ("2024/dive-01", "2024/dive-02"):
        shutil.copytree(archive.root / name, subset / name)
    out = tmp_path / "dask"
    result = run_batch(
        [subset],
        archive.config,
        out,
        executor=DaskExecutor(address=None, workers=2, processes=False),
        estimator=ESTIMATOR,
    )
    assert (result.done, result.failed) == (2, 0)
    for folder in ("2024__dive-01__mission", "2024__dive-02__mission"):
        for name in ("trajectory.tum", "trajectory.csv"):
            assert (out / folder / name).read_bytes() == (pool_out / folder / name).read_bytes()
