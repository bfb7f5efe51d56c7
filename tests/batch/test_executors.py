"""Executors: every task reported once, failures isolated, the same results on every engine."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from smoother.batch import executors
from smoother.batch.executors import DaskExecutor, LocalPoolExecutor, import_distributed
from smoother.batch.job import MissionOutcome, Status
from smoother.errors import ConfigError
from tests.batch.conftest import make_task, write_bag
from tests.batch.fakes import fake_job, raw_job


def _tasks(tmp_path: Path, contents: dict[str, bytes]):
    return [
        make_task(name, tmp_path / "out", write_bag(tmp_path / "in" / f"{name}.bag", content))
        for name, content in contents.items()
    ]


def _run(executor, job, tasks) -> dict[str, MissionOutcome]:
    outcomes: list[MissionOutcome] = []
    executor.run(job, tasks, outcomes.append)
    assert sorted(o.mission_id for o in outcomes) == sorted(t.mission_id for t in tasks)
    return {o.mission_id: o for o in outcomes}


CONTENTS = {"a": b"first", "b": b"CORRUPT", "c": b"BUG", "d": b"fourth"}


def _check_mixed(outcomes: dict[str, MissionOutcome]) -> None:
    assert {k: o.status for k, o in outcomes.items()} == {
        "a": Status.DONE, "b": Status.FAILED, "c": Status.FAILED, "d": Status.DONE,
    }  # fmt: skip
    assert outcomes["b"].error_type == "BagError"
    assert outcomes["c"].error == "ValueError: an unexpected bug"


def test_local_pool_isolates_failures_and_runs_in_two_processes(tmp_path: Path) -> None:
    outcomes = _run(LocalPoolExecutor(2), fake_job, _tasks(tmp_path, CONTENTS))
    _check_mixed(outcomes)
    assert all(o.worker.split(":")[1] != str(__import__("os").getpid()) for o in outcomes.values())


def test_local_pool_survives_a_worker_that_dies(tmp_path: Path) -> None:
    contents = {"a": b"one", "b": b"CRASH", "c": b"three", "d": b"four", "e": b"five"}
    outcomes = _run(LocalPoolExecutor(2), fake_job, _tasks(tmp_path, contents))
    assert outcomes["b"].status is Status.FAILED and outcomes["b"].error_type == "WorkerDied"
    assert "worker process died" in (outcomes["b"].error or "")
    assert all(outcomes[k].status is Status.DONE for k in "acde")


def test_a_job_that_raises_is_reported_not_propagated(tmp_path: Path) -> None:
    tasks = _tasks(tmp_path, {"ok": b"", "raise-me": b""})
    outcomes = _run(LocalPoolExecutor(1), raw_job, tasks)
    assert outcomes["ok"].status is Status.DONE
    assert outcomes["raise-me"].error == "RuntimeError: job raised for raise-me"


def test_dask_local_cluster_gives_byte_identical_outputs(tmp_path: Path) -> None:
    local_tasks = _tasks(tmp_path / "local", CONTENTS)
    dask_tasks = _tasks(tmp_path / "dask", CONTENTS)
    _check_mixed(_run(LocalPoolExecutor(2), fake_job, local_tasks))
    dask = DaskExecutor(address=None, workers=2, processes=False)
    assert dask.description == "Dask LocalCluster, 2 worker threads"
    _check_mixed(_run(dask, fake_job, dask_tasks))
    for name in ("a", "d"):
        for file in ("trajectory.tum", "config.toml"):
            local = (tmp_path / "local" / "out" / name / file).read_bytes()
            assert local == (tmp_path / "dask" / "out" / name / file).read_bytes()


def test_missing_dask_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ConfigError, match=r"hydronav\[dask\]"):
        import_distributed()


def test_unreachable_scheduler_is_one_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(executors, "_CONNECT_TIMEOUT_S", 1)
    executor = DaskExecutor(address="tcp://127.0.0.1:9", workers=0)
    with pytest.raises(
        ConfigError, match=r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1:9"
    ):
        executor.run(fake_job, _tasks(tmp_path, {"a": b""}), lambda outcome: None)


def test_worker_counts_are_checked() -> None:
    with pytest.raises(ConfigError, match="at least 1 worker"):
        LocalPoolExecutor(0)
    with pytest.raises(ConfigError, match="at least 1 worker"):
        DaskExecutor(address=None, workers=0)


def test_an_existing_scheduler_runs_the_same_tasks(tmp_path: Path) -> None:
    distributed = import_distributed()
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None
    ) as cluster:
        executor = DaskExecutor(address=cluster.scheduler_address, workers=0)
        assert executor.description == f"Dask scheduler {cluster.scheduler_address}"
        outcomes = _run(executor, fake_job, _tasks(tmp_path, {"a": b"one", "b": b"CORRUPT"}))
    assert outcomes["a"].status is Status.DONE and outcomes["b"].status is Status.FAILED
