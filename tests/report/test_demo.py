"""``hydronav demo``: simulate (or take a sample), compare, report; an earlier demo is replaced."""

from __future__ import annotations

import json
from pathlib import Path

from click.testing import CliRunner

from smoother.cli import main

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample" / "lake-transect"


def test_demo_simulates_compares_and_replaces_an_earlier_demo(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # nothing of the checkout is needed
    args = ["demo", "-o", "out", "--duration", "20", "--estimator", "isam2", "-q", "-j", "1"]
    runner = CliRunner()
    first = runner.invoke(main, args)
    assert first.exit_code == 0, first.output
    assert (tmp_path / "out" / "compare" / "report.html").is_file()
    assert (tmp_path / "out" / "simulated" / "truth.tum").is_file()
    assert "isam2" in first.output and "horizontal RMS" in first.output
    assert "seabed mapped" in first.output  # the A50 message's beam ranges
    assert 'id="seabed"' in (tmp_path / "out" / "compare" / "report.html").read_text()
    again = runner.invoke(main, [*args, "--json"])  # an earlier demo's folder is replaced
    assert again.exit_code == 0, again.output
    assert json.loads(again.output)["estimators"][0]["estimator"] == "isam2"
    (tmp_path / "other").mkdir()
    refused = runner.invoke(main, [*args[:1], "-o", "other", *args[3:]])
    assert refused.exit_code == 1
    assert refused.output.count("\n") == 1


def test_demo_on_a_sample_folder(tmp_path: Path) -> None:
    runner = CliRunner()
    wrong = runner.invoke(main, ["demo", "-o", str(tmp_path / "d"), "--sample", str(tmp_path)])
    assert wrong.exit_code == 1 and "no mission" in wrong.output
    both = runner.invoke(
        main, ["demo", "-o", str(tmp_path / "d"), "--sample", str(SAMPLE), "--duration", "5"]
    )
    assert both.exit_code == 1 and "not with --sample" in both.output
