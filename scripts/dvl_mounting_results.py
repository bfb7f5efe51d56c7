"""The DVL rotation `hydronav inspect` recovers from simulated recordings (docs/results.md).

For each scenario and each DVL mounting rotation (relative to the configured one) the
simulator writes a bag whose config.toml states the configured, i.e. wrong, mounting;
``inspect_bags`` fits the DVL rotation from the recording; the table gives the angle
between the fitted and the true rotation (scenario.json), the same error as a rotation
vector about the body axes (``R_b_dvl,true = Exp(e_b) R_b_dvl,fitted``) and the fit's
sigmas about the body axes.

    .venv/bin/python scripts/dvl_mounting_results.py [--seed 1] [--quick]
        [--scenarios survey lake-transect identification]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from smoother.bag import inspect_bags
from smoother.bag.dvl_mounting import rotation_error_deg
from smoother.config.loader import load_config
from smoother.rotations import rpy_to_R, so3_log
from smoother.simulate.options import Quirks
from smoother.simulate.recording import write_mission
from smoother.simulate.scenarios import SCENARIOS as SIMULATED

ROTATIONS = {
    "pitched 90 deg": (0.0, 90.0, 0.0),
    "yawed 180 deg": (0.0, 0.0, 180.0),
    "yawed 45 deg": (0.0, 0.0, 45.0),
    "2 deg misalignment": (2.0, 0.0, 0.0),
}
SCENARIOS = ("survey", "lake-transect")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="120 s missions instead of full")
    parser.add_argument("--scenarios", nargs="+", choices=sorted(SIMULATED), default=SCENARIOS)
    args = parser.parse_args()
    print(
        "| scenario | DVL rotation | true rpy deg | fitted rpy deg | error deg "
        "| error about body x, y, z deg | sigma x, y, z deg | inspect s |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for scenario in args.scenarios:
        for label, rpy in ROTATIONS.items():
            with tempfile.TemporaryDirectory() as tmp:
                folder = Path(tmp) / "sim"
                summary = write_mission(
                    folder,
                    scenario,
                    seed=args.seed,
                    duration_s=120.0 if args.quick else None,
                    quirks=Quirks(dvl_rotation_rpy_deg=rpy),
                )
                info = json.loads((folder / "scenario.json").read_text())
                true = rpy_to_R(*np.deg2rad(info["dvl"]["true_mounting_rpy_deg"]))
                start = time.perf_counter()
                result = inspect_bags([summary.bag], config=load_config(folder / "config.toml"))
                elapsed = time.perf_counter() - start
            fit = result.dvl_mounting
            if fit is None:
                print(f"| {scenario} | {label} | no fit | | | | | |")
                continue
            sigma = ", ".join(f"{s:.2f}" for s in fit.sigma_deg)
            body_error = ", ".join(f"{e:.2f}" for e in np.degrees(so3_log(true @ fit.R_b_dvl.T)))
            print(
                f"| {scenario} | {label} | "
                f"{np.round(info['dvl']['true_mounting_rpy_deg'], 2).tolist()} | "
                f"{np.round(fit.rpy_deg, 2).tolist()} | "
                f"{rotation_error_deg(true, fit.R_b_dvl):.2f} | {body_error} | {sigma} | "
                f"{elapsed:.0f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
