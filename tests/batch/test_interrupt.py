"""Ctrl-C on a real process pool: the run stops, the manifest stays valid, no half results."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.batch.conftest import write_bag

# The child handles Ctrl-C as a program started from a terminal does, even when the test
# runs as a background job of a non-interactive shell (which starts it with SIGINT ignored,
# and Python then installs no KeyboardInterrupt handler).
_SCRIPT = """
import signal
import sys
from pathlib import Path
signal.signal(signal.SIGINT, signal.default_int_handler)
from smoother.batch.executors import LocalPoolExecutor
from smoother.batch.run import run_batch
from tests.batch.fakes import fake_job

root, config, out = (Path(a) for a in sys.argv[1:4])
try:
    run_batch([root], config, out, executor=LocalPoolExecutor(1), estimator="fake", job=fake_job)
except KeyboardInterrupt:
    sys.exit(130)
"""

REPO = Path(__file__).resolve().parents[2]


def _records(manifest: Path) -> dict[str, dict[str, object]]:
    try:
        missions: dict[str, dict[str, object]] = json.loads(manifest.read_text())["missions"]
    except (OSError, ValueError):
        return {}
    return missions


def test_sigint_stops_cleanly(tmp_path: Path, config_path: Path) -> None:
    root, out = tmp_path / "archive", tmp_path / "out"
    names = [f"m{i}" for i in range(20)]  # 8 s of work: stopped well before the end
    for name in names:
        write_bag(root / f"{name}.bag", b"SLOW " + name.encode())
    child = subprocess.Popen(
        [sys.executable, "-c", _SCRIPT, str(root), str(config_path), str(out)], cwd=REPO
    )
    deadline = time.monotonic() + 20
    while not _records(out / "manifest.json") and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _records(out / "manifest.json"), "no mission finished in time"
    child.send_signal(signal.SIGINT)  # to the parent only: it forwards to its workers
    assert child.wait(timeout=15) == 130

    records = _records(out / "manifest.json")
    assert 1 <= len(records) < len(names)
    assert all(r["status"] == "done" for r in records.values())
    for record in records.values():
        pid = int(str(record["worker"]).split(":")[1])
        try:
            os.kill(pid, 0)
            alive = True
        except ProcessLookupError:
            alive = False
        assert not alive, "a worker process outlived the run"
    folders = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert not [f for f in folders if f.startswith(".")]  # no staging folder left behind
    # every recorded mission has its folder; a mission whose worker finished between the
    # signal and the manifest's update has a complete folder too (it is redone on resume)
    assert set(records) <= set(folders)
    assert all((out / f / "trajectory.tum").is_file() for f in folders)
    with (out / "summary.csv").open() as handle:
        statuses = [row["status"] for row in csv.DictReader(handle)]
    assert statuses.count("done") == len(records)
    assert statuses.count("pending") == len(names) - len(records)
