"""The hang of the study through the real command: a stamp 290 days late at the end of the
IMU stream once made the EKF split the gap into 10^8 steps. In a subprocess (so a hang is
killed, not waited for), within a bound proportional to the bag's size."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.fuzz.corpus import CASES
from tests.fuzz.kit import bound_for

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", ["c4-imu-stamp-end", "c4-log-time-end"])
def test_time_bound_in_a_subprocess(tmp_path, name):
    case = next(c for c in CASES if c.name == name)
    prepared = case.build(tmp_path)
    bag = Path(prepared.args[1])
    command = [str(Path(sys.executable).parent / "hydronav"), *prepared.args]
    done = subprocess.run(
        command, capture_output=True, text=True, timeout=bound_for(bag) + 30.0, check=False
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "stamp_spike" in done.stderr
