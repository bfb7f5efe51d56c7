"""The command line: option checks and one-line errors before any work."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from smoother.batch.job import MissionOutcome, Status
from smoother.cli import main
from smoother.cli.batch import RichBatchProgress
from tests.batch.conftest import write_bag


def _invoke(*args: str) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["batch", *args])
    return result.exit_code, result.stderr


def test_engine_options_exclude_each_other(tmp_path: Path, config_path: Path) -> None:
    write_bag(tmp_path / "a.bag")
    common = [str(tmp_path), "--config", str(config_path), "-o", str(tmp_path / "out")]
    code, stderr = _invoke(*common, "--dask-local", "--scheduler", "tcp://h:1")
    assert code == 2 and "either --dask-local or --scheduler" in stderr
    code, stderr = _invoke(*common, "--scheduler", "tcp://h:1", "--workers", "2")
    assert code == 2 and "--workers does not apply to --scheduler" in stderr
    code, stderr = _invoke(*common, "--workers", "0")
    assert code == 1 and stderr == "hydronav: error: --workers 0: give at least 1 worker\n"
    assert not (tmp_path / "out").exists()


def test_unknown_estimator_and_bad_config_are_one_line(tmp_path: Path, config_path: Path) -> None:
    write_bag(tmp_path / "a.bag")
    out = str(tmp_path / "out")
    code, stderr = _invoke(
        str(tmp_path), "--config", str(config_path), "-o", out, "--estimator", "x"
    )
    assert code == 1 and stderr.startswith("hydronav: error: unknown estimator 'x'")
    assert stderr.count("\n") == 1
    code, stderr = _invoke(str(tmp_path), "--config", str(tmp_path / "none.toml"), "-o", out)
    assert code == 1 and "no such configuration file" in stderr and stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_no_missions_is_one_line(tmp_path: Path, config_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    code, stderr = _invoke(
        str(tmp_path / "empty"), "--config", str(config_path), "-o", str(tmp_path / "out")
    )
    assert code == 1 and "no missions found" in stderr and stderr.count("\n") == 1


def test_progress_prints_failures_verbatim(capsys: pytest.CaptureFixture[str]) -> None:
    message = "topic /dvl/twist of [topics.dvl] is not in the bag"
    outcome = MissionOutcome("2024/dive", Status.FAILED, 1.0, message, "BagError", None, "h:1")
    with RichBatchProgress(quiet=False) as progress:
        progress.start(total=3, to_run=1, engine="local process pool, 2 workers")
        progress.advance(outcome)
    err = capsys.readouterr().err
    assert "3 missions: 2 up to date, 1 to run on local process pool, 2 workers" in err
    assert f"failed 2024/dive: {message}" in err
    assert "3/3" in err and "1 failed" in err
