"""The numbers of docs/results.md ``## Calibration`` (run by hand).

For each ``--seeds`` value: a truth vehicle with every coefficient 20-40 % off the packaged
Falcon (:class:`smoother.simulate.truth_vehicle.CoefficientOffsets`, drawn from the seed),
flown through the identification scenario (240 s) and the lake transect (220 s, held out),
realistic sensors; with the truth's structure equal to the model's (``--mismatch`` adds the
simulator's field mismatch on top: coupling, drag growing with speed, thrust loss, lag).

- the model identified from the identification mission (``identify_model``): the
  coefficients against the truth (how many identified, the largest |error| / sigma), and
  the open-loop surge replays against the DVL on both missions;
- the lake transect without the DVL (smoother, current held): the configured model, the
  ``--calibration`` workflow with the scales of the identification mission and of another
  lake transect with the DVL, the identified model (alone and with the other lake
  transect's scales) and the truth's coefficients (the floor); on the held-out transect of
  the replays, and over ``--held-out`` transects of the same truth vehicle (seeds 100 + s
  + 10 k, the first that one): per model the mean and spread of the % of path, on which the
  claim is judged (one run's IMU and heading noise decides at the floor);
- the magnetometer: the full dance and the yaw-only one with hard iron of half the field
  and soft iron of 20 % (the errors of what each model claims to determine).

    python scripts/calibration_results.py --seeds 1 2 3 [--mismatch] [--held-out 5]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace

import numpy as np

from smoother.calibration import ModelCalibration
from smoother.config.model import Config
from smoother.estimate import Estimate, EstimatorOptions
from smoother.identify.fit import Status
from smoother.identify.magnetometer import calibrate_iron
from smoother.identify.parameters import model_parameters
from smoother.identify.run import Identification, identify_model
from smoother.pipeline.registry import run_estimator
from smoother.sensors import magnetometer
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.mag_dance import Iron, dance_attitudes
from smoother.simulate.mission import default_config
from smoother.simulate.truth_vehicle import CoefficientOffsets, truth_vehicle


def horizontal_errors(estimate: Estimate, sim: Simulation) -> tuple[float, float, float]:
    """RMS and final horizontal error (m) and the path length (m)."""
    truth = sim.truth.at(estimate.t_ns).p_n[:, :2]
    error = np.linalg.norm(estimate.p_n[:, :2] - truth, axis=1)
    path = float(np.sum(np.linalg.norm(np.diff(truth, axis=0), axis=1)))
    return float(np.sqrt(np.mean(error**2))), float(error[-1]), path


def no_dvl(
    sim: Simulation, config: Config, calibration: ModelCalibration | None
) -> tuple[float, float, float]:
    """RMS horizontal error (m), it in % of the path, final error (m) without the DVL."""
    options = EstimatorOptions(use_dvl=False, model_calibration=calibration)
    rms, final, path = horizontal_errors(
        run_estimator(sim.sensor_data, config, "isam2", options), sim
    )
    return rms, 100.0 * rms / path, final


def spread_row(seed: int, label: str, percent: list[float]) -> str:
    """The mean, standard deviation, least and largest % of path over held-out missions."""
    p = np.array(percent)
    return (
        f"| {seed} | {label} | {p.mean():.2f} | {p.std(ddof=1) if p.size > 1 else 0.0:.2f} | "
        f"{p.min():.2f} | {p.max():.2f} |"
    )


def scales_of(sim: Simulation, config: Config, label: str) -> ModelCalibration:
    """The model scales the smoother calibrates on ``sim`` with the DVL and ``config``."""
    estimate = run_estimator(sim.sensor_data, config, "isam2", EstimatorOptions())
    return ModelCalibration.from_mapping(
        json.loads(estimate.files["calibration.json"]), source=label
    )


def z_scores(result: Identification, truth_config: Config) -> dict[str, float]:
    """(estimate - truth) / sigma of every identified coefficient."""
    truth = {p.name: p.configured for p in model_parameters(truth_config.vehicle)}
    return {
        e.parameter.name: (e.value - truth[e.parameter.name]) / e.sigma
        for e in result.fit.estimates
        if e.status is Status.IDENTIFIED
    }


def z_summary(z: list[float]) -> str:
    """RMS of the z-scores and how many lie beyond 2 and 3."""
    a = np.abs(np.array(z))
    return (
        f"{a.size} identified: RMS {np.sqrt(np.mean(a**2)):.2f}, "
        f"{np.count_nonzero(a > 2.0)} beyond 2 sigma, {np.count_nonzero(a > 3.0)} beyond 3"
    )


def coefficient_row(seed: int, result: Identification, truth_config: Config) -> str:
    truth = {p.name: p.configured for p in model_parameters(truth_config.vehicle)}
    identified = [e for e in result.fit.estimates if e.status is Status.IDENTIFIED]
    z = z_scores(result, truth_config)
    worst = max(z, key=lambda k: abs(z[k]))
    beyond = [k for k, v in z.items() if abs(v) > 3.0]
    separable = sum(e.status is Status.NOT_SEPARABLE for e in result.fit.estimates)
    held = sum(e.status is Status.NOT_EXCITED for e in result.fit.estimates)
    off = [
        abs(e.value / truth[e.parameter.name] - 1.0)
        for e in identified
        if e.parameter.group in ("added_mass", "linear_damping", "quadratic_damping")
        and e.parameter.index in (0, 1, 5)
    ]
    return (
        f"| {seed} | {len(identified)} | {separable} | {held} | {worst} {z[worst]:+.2f} | "
        f"{', '.join(beyond) or 'none'} | {100 * max(off):.1f} | {len(result.fit.warnings)} |"
    )


def model_rows(seeds: list[int], mismatch: bool, held_out: int) -> None:
    config = default_config()
    coefficients, replays, navigation, spreads, scores = [], [], [], [], []
    every_z: list[float] = []
    for seed in seeds:
        offsets = CoefficientOffsets.drawn(seed, 0.2, 0.4)

        def fly(name: str, mission_seed: int, offsets: CoefficientOffsets = offsets) -> Simulation:
            return run_scenario(name, seed=mission_seed, truth_offsets=offsets, mismatch=mismatch)

        train = fly("identification", seed)
        lake = fly("lake-transect", 100 + seed)
        other_lake = fly("lake-transect", 300 + seed)
        result = identify_model([train.sensor_data], config, held_out=[lake.sensor_data])
        truth = replace(config, vehicle=truth_vehicle(config.vehicle, offsets))
        coefficients.append(coefficient_row(seed, result, truth))
        z = z_scores(result, truth)
        every_z += list(z.values())
        scores.append(f"seed {seed}: " + ", ".join(f"{k} {v:+.2f}" for k, v in z.items()))
        for r in result.replays:
            label = "lake transect (held out)" if r.held_out else "identification"
            replays.append(
                f"| {seed} | {label} | {r.identified.surge_rms:.4f} | {r.configured.surge_rms:.4f}"
                f" | {r.identified.sway_rms:.4f} | {r.configured.sway_rms:.4f} |"
            )
        cases = (
            ("configured", config, None),
            ("--calibration (identification mission)", config, scales_of(train, config, "id")),
            ("--calibration (lake transect)", config, scales_of(other_lake, config, "lake")),
            ("identified", result.identified, None),
            (
                "identified, --calibration (lake transect)",
                result.identified,
                scales_of(other_lake, result.identified, "lake"),
            ),
            ("truth coefficients", truth, None),
        )
        lakes = [lake] + [fly("lake-transect", 100 + seed + 10 * k) for k in range(1, held_out)]
        for label, cfg, calibration in cases:
            runs = [no_dvl(mission, cfg, calibration) for mission in lakes]
            rms, percent, final = runs[0]
            navigation.append(f"| {seed} | {label} | {rms:.2f} | {percent:.2f} | {final:.2f} |")
            spreads.append(spread_row(seed, label, [r[1] for r in runs]))
        print(f"seed {seed} done", file=sys.stderr, flush=True)
    print("\nCoefficients (identification mission):\n", flush=True)
    print(
        "| seed | identified | not separable | not excited | largest error/sigma | beyond 3 sigma"
        " | largest surge/sway/yaw damping or inertia error (%) | warnings |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(coefficients))
    print("\n(estimate - truth) / sigma of every identified coefficient:\n")
    print("\n".join(scores))
    print(f"\nall seeds: {z_summary(every_z)}")
    print("\nOpen-loop replay against the DVL:\n")
    print(
        "| seed | mission | surge RMS identified (m/s) | configured | sway RMS identified | "
        "configured |"
    )
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(replays))
    print("\nLake transect without the DVL:\n")
    print("| seed | model | RMS (m) | % of path | final (m) |")
    print("| --- | --- | --- | --- | --- |")
    print("\n".join(navigation))
    print(
        f"\nWithout the DVL on {held_out} held-out lake transects of the same truth vehicle"
        " (% of path):\n"
    )
    print("| seed | model | mean | spread (std) | least | largest |")
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(spreads))


def magnetometer_rows(seeds: list[int]) -> None:
    spec = default_config().sensors.mag
    assert spec is not None
    field = float(np.linalg.norm(spec.field_n))
    print("\nMagnetometer (hard iron 50 % of the field, soft iron 20 %, 180 s at 20 Hz):\n")
    print(
        "| seed | recording | model | coverage (%) | spread before (%) | after (%) | "
        "hard iron error (nT) | soft iron error (max entry) |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    t = np.arange(3600) / 20.0
    for seed in seeds:
        iron = Iron.drawn(seed, 0.5, 0.2, field)
        truth = replace(spec, hard_iron=iron.hard_iron, soft_iron=iron.soft_iron)
        for dance in ("mag-dance", "mag-dance-yaw"):
            R_nb = dance_attitudes(dance, t)
            rng = np.random.default_rng(seed)
            m = magnetometer(R_nb, truth) + rng.normal(0.0, spec.noise_sigma, (t.shape[0], 3))
            c = calibrate_iron(m, spec)
            hard = np.abs(c.hard_iron - iron.hard_iron)
            soft = np.abs(c.soft_iron - iron.soft_iron)
            if c.model.value == "horizontal components":
                # what that model claims, level: b_xy plus the soft iron's share of the down
                # field (A_xz, A_yz times F_D), and the horizontal 2x2 block
                level = iron.hard_iron[:2] + iron.soft_iron[:2, 2] * spec.field_n[2]
                hard, soft = np.abs(c.hard_iron[:2] - level), soft[:2, :2]
            print(
                f"| {seed} | {dance} | {c.model.value} | {100 * c.coverage:.0f} | "
                f"{100 * c.spread_before:.2f} | {100 * c.spread_after:.2f} | "
                f"{1e9 * float(np.max(hard)):.1f} | {float(np.max(soft)):.4f} |"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--mismatch", action="store_true", help="add the field mismatch")
    parser.add_argument("--skip-model", action="store_true")
    parser.add_argument(
        "--held-out", type=int, default=5, help="held-out lake transects per seed (mean, spread)"
    )
    args = parser.parse_args()
    if not args.skip_model:
        model_rows(args.seeds, args.mismatch, max(1, args.held_out))
    magnetometer_rows(args.seeds)


if __name__ == "__main__":
    main()
