"""The numbers of docs/results.md ``## AHRS heading`` and ``## Torpedo AUV`` (run by hand).

- AHRS heading without a magnetometer: the lake transect (220 s) and the 30 min survey
  recorded with both a magnetometer and the IMU's AHRS orientation
  (``Recording(heading=BOTH)``, the simulated AHRS of
  :class:`smoother.simulate.recording_options.AhrsErrors`, magnetic north with the
  configured declination); the smoother with the magnetometer and, on the same data,
  with ``--no-mag`` (the AHRS): horizontal RMS, their ratio, yaw RMS against the truth;
- a 3 deg AHRS heading bias on the survey with ``[sensors.ahrs] heading_bias = true``:
  the estimated bias and its sigma;
- the torpedo AUV (``torpedo-survey``, 10 min, a REMUS-100 class vehicle steered by its
  fins, AHRS without a magnetometer, dvl_msgs): with the DVL, and a 120 s DVL outage
  with and without the hydrodynamic model (error growth across it).

Every row ends with the verdict on the smoother's result.

    python scripts/sensor_results.py --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Iterator

import numpy as np
from smoother_results import (
    distance,
    growth_after,
    horizontal_error,
    rms,
    smoothed_with_summary,
    table,
    verdict,
)

from smoother.config.model import Config
from smoother.estimate import Estimate
from smoother.graph.options import SmootherOptions
from smoother.graph.run import run_isam2
from smoother.quaternions import yaw
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.recording_options import AhrsErrors, HeadingTopics, Recording

BIAS_DEG = 3.0
TORPEDO_OUTAGE_S = (240.0, 360.0)


def yaw_rms_deg(estimate: Estimate, sim: Simulation) -> float:
    difference = yaw(estimate.q_nb_wxyz) - yaw(sim.truth.at(estimate.t_ns).q_nb_wxyz)
    return math.degrees(rms(np.angle(np.exp(1j * difference))))


def with_bias_estimated(config: Config) -> Config:
    ahrs = config.sensors.ahrs
    if ahrs is None:
        raise ValueError("the recording has no AHRS")
    sensors = dataclasses.replace(config.sensors, ahrs=dataclasses.replace(ahrs, heading_bias=True))
    return dataclasses.replace(config, sensors=sensors)


def ahrs_row(scenario: str, seed: int) -> str:
    sim = run_scenario(scenario, seed=seed, recording=Recording(heading=HeadingTopics.BOTH))
    runs = {}
    for use_mag in (True, False):
        result = run_isam2(sim.sensor_data, sim.config, SmootherOptions(use_mag=use_mag))
        runs[result.summary["heading_source"]] = smoothed_with_summary(result)
    mag, ahrs = runs["magnetometer"], runs["ahrs"]
    mag_rms, ahrs_rms = rms(horizontal_error(mag, sim)), rms(horizontal_error(ahrs, sim))
    return (
        f"| {scenario} | {seed} | {distance(sim, mag.t_ns):.0f} | {mag_rms:.3f} | "
        f"{ahrs_rms:.3f} | {ahrs_rms / mag_rms:.2f} | {yaw_rms_deg(mag, sim):.3f} | "
        f"{yaw_rms_deg(ahrs, sim):.3f} | {verdict(mag, sim)} / {verdict(ahrs, sim)} |"
    )


def bias_row(seed: int) -> str:
    recording = Recording(heading=HeadingTopics.BOTH, ahrs=AhrsErrors(heading_bias_deg=BIAS_DEG))
    sim = run_scenario("survey", seed=seed, recording=recording)
    result = run_isam2(sim.sensor_data, with_bias_estimated(sim.config), SmootherOptions())
    bias = result.calibration["ahrs_heading_bias"]
    estimate = smoothed_with_summary(result)
    return (
        f"| {seed} | {result.summary['heading_source']} | {BIAS_DEG:.1f} | "
        f"{bias['value_deg']:.3f} | {bias['sigma_deg']:.3f} | "
        f"{abs(bias['value_deg'] - BIAS_DEG):.3f} | {rms(horizontal_error(estimate, sim)):.3f} | "
        f"{verdict(estimate, sim)} |"
    )


def torpedo_row(seed: int) -> str:
    sim = run_scenario("torpedo-survey", seed=seed)
    result = run_isam2(sim.sensor_data, sim.config, SmootherOptions())
    estimate = smoothed_with_summary(result)
    error = rms(horizontal_error(estimate, sim))
    path = distance(sim, estimate.t_ns)
    growths = []
    for hydro in (True, False):
        options = SmootherOptions(
            dvl_outages_s=(TORPEDO_OUTAGE_S,), use_hydro=hydro, compute_marginals=False
        )
        outage = smoothed_with_summary(run_isam2(sim.sensor_data, sim.config, options))
        growths.append(growth_after(outage, sim, *TORPEDO_OUTAGE_S)[0])
    return (
        f"| {seed} | {result.summary['heading_source']} | {path:.0f} | {error:.3f} | "
        f"{100 * error / path:.3f} | {yaw_rms_deg(estimate, sim):.3f} | {growths[0]:.3f} | "
        f"{growths[1]:.3f} | {growths[0] / growths[1]:.3f} | {verdict(estimate, sim)} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()

    def ahrs_rows() -> Iterator[str]:
        for scenario in ("lake-transect", "survey"):
            for seed in args.seeds:
                yield ahrs_row(scenario, seed)

    table(
        "| scenario | seed | path (m) | magnetometer RMS (m) | AHRS RMS (m) | ratio | "
        "magnetometer yaw RMS (deg) | AHRS yaw RMS (deg) | verdict (magnetometer / AHRS) |",
        ahrs_rows,
    )
    table(
        "| seed | heading source | true bias (deg) | estimated (deg) | sigma (deg) | error (deg) "
        "| horizontal RMS (m) | verdict |",
        lambda: (bias_row(seed) for seed in args.seeds),
    )
    table(
        "| seed | heading source | path (m) | RMS (m) | % of path | yaw RMS (deg) | "
        "outage growth with model (m) | without (m) | ratio | verdict |",
        lambda: (torpedo_row(seed) for seed in args.seeds),
    )


if __name__ == "__main__":
    main()
