"""``hydronav simulate``: outputs, one-line errors, nothing left behind on failure."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from smoother.cli import main
from smoother.errors import OutputError
from smoother.simulate import bagwriter
from smoother.simulate.recording import write_mission


def _invoke(args: list[str]) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["simulate", *args])
    return result.exit_code, result.output


def test_simulate_writes_the_mission_folder(tmp_path: Path) -> None:
    out = tmp_path / "mission-out"
    code, output = _invoke(
        ["--scenario", "lake-transect", "--seed", "1", "--duration", "3", "-q", "-o", str(out)]
    )
    assert code == 0, output
    assert sorted(p.name for p in out.iterdir()) == [
        "config.toml",
        "mission",
        "scenario.json",
        "truth.csv",
        "truth.tum",
    ]
    assert (out / "mission" / "mission.mcap").is_file()


def test_ros1_format_writes_mission_bag(tmp_path: Path) -> None:
    out = tmp_path / "ros1"
    code, output = _invoke(
        [
            "--scenario",
            "survey",
            "--seed",
            "2",
            "--duration",
            "2",
            "--format",
            "ros1",
            "--perfect-sensors",
            "--no-mismatch",
            "-q",
            "-o",
            str(out),
        ]
    )
    assert code == 0, output
    assert (out / "mission.bag").is_file()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "moon-landing", "--seed", "1"], "unknown scenario 'moon-landing'"),
        (["--scenario", "survey", "--seed", "1", "--duration", "-5"], "duration must be"),
        (["--scenario", "survey", "--seed", "1", "--truth-rate", "7"], "truth rate 7 Hz"),
        (["--scenario", "survey", "--seed", "-3"], "seed must be a non-negative integer"),
        (["--scenario", "survey", "--seed", "1", "--format", "ros3"], "unknown --format 'ros3'"),
        (["--scenario", "survey", "--seed", "1", "--dvl-message", "x"], "unknown --dvl-message"),
    ],
)
def test_bad_input_gives_one_line_and_no_folder(
    tmp_path: Path, args: list[str], message: str
) -> None:
    out = tmp_path / "out"
    code, output = _invoke([*args, "-o", str(out)])
    assert code == 1
    assert output.count("\n") == 1 and message in output, output
    assert list(tmp_path.iterdir()) == []


def test_existing_output_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code, output = _invoke(
        ["--scenario", "lake-transect", "--seed", "1", "--duration", "2", "-o", str(out)]
    )
    assert code == 1 and output.count("\n") == 1 and "exists already" in output
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_interrupted_run_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = {"n": 0}
    original = bagwriter.BagSink.write

    def failing_write(self: bagwriter.BagSink, *args: object, **kwargs: object) -> None:
        calls["n"] += 1
        if calls["n"] == 2:
            raise OutputError("disk full")
        original(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(bagwriter.BagSink, "write", failing_write)
    with pytest.raises(OutputError, match="disk full"):
        write_mission(tmp_path / "out", "lake-transect", seed=1, duration_s=45.0)
    assert list(tmp_path.iterdir()) == []


def test_terminated_command_leaves_nothing(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-c",
        "from smoother.cli import main; main()",
        "simulate",
        "--scenario",
        "survey",
        "--seed",
        "1",
        "-q",
        "-o",
        str(tmp_path / "out"),
    ]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60.0
        while not list(tmp_path.glob(".out.partial-*/mission")) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process.poll() is None, "the simulation ended before it could be interrupted"
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=60.0) == 128 + signal.SIGTERM
    finally:
        if process.poll() is None:
            process.kill()
    assert list(tmp_path.iterdir()) == []
