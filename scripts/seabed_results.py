"""The seabed map's accuracy on the simulated seabed-survey (docs/results.md, "Seabed map").

    PYTHONPATH=. python scripts/seabed_results.py --seed 1

Simulates the survey with the Water Linked A50 message (beam ranges) over its terrain and
over a flat seabed, runs the smoother (isam2) and the paper's kinematic EKF, maps each and
prints Markdown tables: the map's height error per cell against the simulated seabed next
to the per-point sigmas, and per crossing the registered offset against the difference of
the two passes' true navigation errors (estimate minus truth at each pass's report nearest
the crossing). Each map places the beams with the DVL tilt its crossings show (the
default); the comment lines give it.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from smoother.estimate import Estimate, EstimatorOptions
from smoother.mapping.grid import grid_points
from smoother.mapping.registration import DETERMINED
from smoother.mapping.seabed_map import SeabedMap, build_map
from smoother.pipeline.registry import run_estimator
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation
from smoother.simulate.scenarios import get_scenario
from smoother.simulate.seabed import Seabed

ESTIMATORS = ("isam2", "ekf-kinematic")


def _height_row(name: str, sim: Simulation, seabed: SeabedMap, truth: Seabed) -> str:
    p = seabed.points.p_n
    error = p[:, 2] - truth.depth_at(p[:, 0], p[:, 1])
    errors = grid_points(
        np.column_stack([p[:, :2], error]), seabed.points.sigma_v, seabed.grid.spec
    )
    cells = errors.count > 0
    cell_rms = float(np.sqrt(np.mean(errors.mean[cells] ** 2)))
    _, d_n, d_e = truth.depth_and_gradient(p[:, 0], p[:, 1])
    slope_sigma = np.sqrt(
        seabed.points.sigma_v**2 + 0.5 * (d_n**2 + d_e**2) * seabed.points.sigma_h**2
    )
    z = error / slope_sigma
    return (
        f"| {name} | {len(seabed.points)} | {int(cells.sum())} | {cell_rms:.3f} | "
        f"{float(np.median(seabed.points.sigma_v)):.3f} | {float(np.median(slope_sigma)):.3f} | "
        f"{float(np.median(seabed.points.sigma_h)):.3f} | {float(np.sqrt(np.mean(z**2))):.2f} |"
    )


def _nav_error(estimate: Estimate, sim: Simulation, t_ns: int) -> np.ndarray:
    k = int(np.clip(np.searchsorted(estimate.t_ns, t_ns), 0, len(estimate) - 1))
    result: np.ndarray = estimate.p_n[k, :2] - sim.truth.at(np.array([estimate.t_ns[k]])).p_n[0, :2]
    return result


def _crossing_rows(name: str, estimate: Estimate, sim: Simulation, seabed: SeabedMap) -> list[str]:
    rows = []
    t0 = int(sim.sensor_data.t_start_ns)
    for k, c in enumerate(seabed.crossings, start=1):
        truth = _nav_error(estimate, sim, c.pass_b.t_closest_ns) - _nav_error(
            estimate, sim, c.pass_a.t_closest_ns
        )
        r = c.registration
        error = float(np.linalg.norm(r.offset_n - truth))
        bound = 0.1 + 0.3 * float(np.linalg.norm(truth))
        verdict = ("yes" if error <= bound else "NO") if r.status == DETERMINED else "-"
        sigma = "inf" if not np.isfinite(r.sigma_major_m) else f"{r.sigma_major_m:.3f}"
        rows.append(
            f"| {name} | {k} | {(c.pass_a.t_closest_ns - t0) * 1e-9:.0f} / "
            f"{(c.pass_b.t_closest_ns - t0) * 1e-9:.0f} | {truth[0]:.2f}, {truth[1]:.2f} | "
            f"{r.offset_n[0]:.2f}, {r.offset_n[1]:.2f} | {error:.3f} | {bound:.3f} | {sigma} | "
            f"{r.status} | {verdict} | {c.height.rms_m:.3f} |"
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    flat_scenario = dataclasses.replace(get_scenario("seabed-survey"), seabed=Seabed(depth=20.0))
    heights, crossings = [], []
    for label, scenario in (("terrain", get_scenario("seabed-survey")), ("flat", flat_scenario)):
        sim = run_scenario(scenario, seed=args.seed, dvl_message=DvlMessage.A50)
        for name in ESTIMATORS:
            started = time.perf_counter()
            estimate = run_estimator(sim.sensor_data, sim.config, name, EstimatorOptions())
            run_s = time.perf_counter() - started
            started = time.perf_counter()
            seabed = build_map(estimate, sim.sensor_data, sim.config)
            map_s = time.perf_counter() - started
            tag = f"{name}, {label}"
            heights.append(_height_row(tag, sim, seabed, scenario.seabed))
            crossings.extend(_crossing_rows(tag, estimate, sim, seabed))
            tilt = None if seabed.tilt is None else seabed.tilt.to_json()
            print(f"# {tag}: estimate {run_s:.1f} s, map {map_s:.1f} s, tilt {tilt}", flush=True)
    print(
        "\n| estimator, seabed | points | cells | height error RMS per cell (m) | "
        "median sigma_v (m) | median sigma with slope (m) | median sigma_h (m) | "
        "RMS of error / sigma |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    print("\n".join(heights))
    print(
        "\n| estimator, seabed | crossing | passes (s) | true e_B - e_A (N, E; m) | registered "
        "(N, E; m) | error (m) | bound 0.1 m + 30 % (m) | 1-sigma worse axis (m) | status | "
        "within | height RMS (m) |"
    )
    print("| --- | ---: | --- | --- | --- | ---: | ---: | ---: | --- | --- | ---: |")
    print("\n".join(crossings))


if __name__ == "__main__":
    main()
