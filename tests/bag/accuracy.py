"""The smoother's horizontal accuracy on a simulated recording, for tests that compare
configurations."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from click.testing import CliRunner

from smoother.cli import main
from smoother.estimate import read_trajectory_csv
from smoother.tum import read_tum


def horizontal_rms_m(folder: Path, config: Path, out: Path) -> float:
    """``hydronav reconstruct`` of ``folder/mission`` with ``config`` into ``out``: the RMS
    horizontal position error against ``folder/truth.tum``, m."""
    args = ["reconstruct", str(folder / "mission"), "--config", str(config), "-q", "-o", str(out)]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, result.output
    estimate = read_trajectory_csv(out / "trajectory.csv")
    truth = read_tum(folder / "truth.tum")
    reference = np.array(
        [np.interp(estimate.t_ns, truth.t_ns, truth.p_n[:, i]) for i in range(2)]
    ).T
    return float(np.sqrt(np.mean(np.sum((estimate.p_n[:, :2] - reference) ** 2, axis=1))))
