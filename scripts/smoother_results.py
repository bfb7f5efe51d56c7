"""The smoother's accuracy numbers of docs/results.md ``## Smoother`` (run by hand).

Simulates the lake transect (about 220 s) and the 30 min survey (realistic
sensors, 0.2 m/s current, model mismatch) for each ``--seeds`` value, runs the
smoother in the configurations of the claims and the kinematic EKF (paper and
extended mode) on the same data, and prints markdown tables:

- with the DVL: horizontal RMS error (m and % of the distance travelled), the
  EKFs' on the same data, position NEES, horizontal current RMS error while
  the DVL reports;
- a 120 s DVL outage on the lake transect: the error growth across it with and
  without the surge model;
- no DVL at all on the lake transect: with the identified (configured) model,
  with the model scales calibrated on an earlier DVL mission (another seed),
  and with a truth vehicle equal to the model;
- the survey with the DVL lost for its last 20 minutes, with the scenario's
  slowly turning current and with a constant one.

Every row ends with the verdict on the smoother's result against its own inputs
(:func:`smoother.evaluation.verdict.judge`; the with-DVL rows also the two EKFs'):
``ok`` on every clean scenario is the verdict's no-false-alarm check.

    python scripts/smoother_results.py --seeds 1 2 3
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable, Iterator

import numpy as np

from smoother.calibration import ModelCalibration
from smoother.estimate import Estimate, EstimatorOptions
from smoother.evaluation.verdict import judge
from smoother.graph.options import SmootherOptions, with_model_calibration
from smoother.graph.run import SmootherResult, run_isam2
from smoother.pipeline.registry import run_estimator
from smoother.simulate import Simulation, run_scenario
from smoother.simulate.scenarios import SCENARIOS, Current

LAKE_OUTAGE_S = (60.0, 180.0)
#: The earlier DVL mission whose calibration the no-DVL runs use.
CALIBRATION_SEED = 5
SURVEY_LOST_FROM_S = 600.0


def horizontal_error(estimate: Estimate, sim: Simulation) -> np.ndarray:
    error: np.ndarray = np.linalg.norm(
        estimate.p_n[:, :2] - sim.truth.at(estimate.t_ns).p_n[:, :2], axis=1
    )
    return error


def distance(sim: Simulation, t_ns: np.ndarray) -> float:
    p = sim.truth.at(t_ns).p_n[:, :2]
    return float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))


def rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(values**2)))


def nees(estimate: Estimate, sim: Simulation) -> float:
    error = estimate.p_n - sim.truth.at(estimate.t_ns).p_n
    return float(np.mean(np.einsum("ni,nij,nj->n", error, np.linalg.inv(estimate.cov_p_n), error)))


def current_rms(estimate: Estimate, sim: Simulation) -> float:
    """Horizontal current error RMS over the keyframes within 1 s of a valid DVL report."""
    if estimate.c_n is None or sim.sensor_data.dvl is None:
        raise ValueError("the current error needs an estimated current and a DVL stream")
    valid_t = sim.sensor_data.dvl.t_ns[sim.sensor_data.dvl.valid]
    near = np.clip(np.searchsorted(valid_t, estimate.t_ns), 1, len(valid_t) - 1)
    gap = np.minimum(
        np.abs(valid_t[near] - estimate.t_ns), np.abs(valid_t[near - 1] - estimate.t_ns)
    )
    covered = gap <= 1_000_000_000
    error = estimate.c_n[:, :2] - sim.truth.at(estimate.t_ns).c_n[:, :2]
    return rms(np.linalg.norm(error[covered], axis=1))


def growth_after(
    estimate: Estimate, sim: Simulation, start_s: float, end_s: float
) -> tuple[float, float]:
    """Error growth (m) from ``start_s`` to the worst point before ``end_s``, and the path (m)."""
    t_s = (estimate.t_ns - estimate.t_ns[0]) * 1e-9
    inside = (t_s >= start_s) & (t_s <= end_s)
    error = horizontal_error(estimate, sim)
    growth = float(error[inside].max() - error[np.searchsorted(t_s, start_s)])
    return growth, distance(sim, estimate.t_ns[inside])


#: The survey scenario with its current held at 0.2 m/s.
CONSTANT_CURRENT_SURVEY = dataclasses.replace(
    SCENARIOS["survey"],
    name="survey-constant-current",
    current=Current(speed=0.2, towards_deg=60.0),
)


def verdict(
    estimate: Estimate, sim: Simulation, outages_s: tuple[tuple[float, float], ...] = ()
) -> str:
    """The verdict's status on ``estimate`` against the simulated recording."""
    options = EstimatorOptions(dvl_outages_s=outages_s)
    return judge(estimate, sim.sensor_data, sim.config, options).status.value


def smoothed_with_summary(result: SmootherResult) -> Estimate:
    """The smoothed estimate with the run's summary (its calibration, for the verdict)."""
    return dataclasses.replace(result.smoothed, summary=result.summary)


def ekf_run(sim: Simulation, extended: bool) -> tuple[float, str]:
    options = EstimatorOptions(extended=extended, output_rate_hz=None)
    estimate = run_estimator(sim.sensor_data, sim.config, "ekf-kinematic", options)
    return rms(horizontal_error(estimate, sim)), verdict(estimate, sim)


def with_dvl_row(name: str, seed: int, sim: Simulation) -> str:
    smoothed = smoothed_with_summary(run_isam2(sim.sensor_data, sim.config))
    error = rms(horizontal_error(smoothed, sim))
    path = distance(sim, smoothed.t_ns)
    (paper, paper_verdict), (extended, extended_verdict) = ekf_run(sim, False), ekf_run(sim, True)
    return (
        f"| {name} | {seed} | {path:.0f} | {error:.3f} | {100 * error / path:.3f} | "
        f"{paper:.3f} | {error / paper:.2f} | {extended:.3f} | {error / extended:.2f} | "
        f"{nees(smoothed, sim):.2f} | {current_rms(smoothed, sim):.4f} | "
        f"{verdict(smoothed, sim)} / {paper_verdict} / {extended_verdict} |"
    )


def outage_row(seed: int, sim: Simulation) -> str:
    growths, verdicts = [], []
    for hydro in (True, False):
        options = SmootherOptions(
            dvl_outages_s=(LAKE_OUTAGE_S,), use_hydro=hydro, compute_marginals=False
        )
        smoothed = smoothed_with_summary(run_isam2(sim.sensor_data, sim.config, options))
        growths.append(growth_after(smoothed, sim, *LAKE_OUTAGE_S)[0])
        verdicts.append(verdict(smoothed, sim, (LAKE_OUTAGE_S,)))
    return (
        f"| {seed} | {growths[0]:.3f} | {growths[1]:.3f} | {growths[0] / growths[1]:.3f} | "
        f"{' / '.join(verdicts)} |"
    )


def no_dvl_row(label: str, seed: int, sim: Simulation, options: SmootherOptions) -> str:
    smoothed = smoothed_with_summary(run_isam2(sim.sensor_data, sim.config, options))
    error = horizontal_error(smoothed, sim)
    path = distance(sim, smoothed.t_ns)
    return (
        f"| {label} | {seed} | {path:.1f} | {rms(error):.2f} | {100 * rms(error) / path:.2f} | "
        f"{error[-1]:.2f} | {nees(smoothed, sim):.2f} | {verdict(smoothed, sim)} |"
    )


def no_dvl_rows(lakes: dict[int, Simulation]) -> Iterator[str]:
    """No DVL: the identified model, the model calibrated on a DVL mission, the true model."""
    earlier = run_scenario("lake-transect", seed=CALIBRATION_SEED)
    calibration = run_isam2(
        earlier.sensor_data, earlier.config, SmootherOptions(compute_marginals=False)
    ).calibration
    calibrated = with_model_calibration(
        SmootherOptions(use_dvl=False),
        ModelCalibration.from_mapping(calibration, source=f"seed {CALIBRATION_SEED}"),
    )
    for seed, sim in lakes.items():
        yield no_dvl_row("identified model", seed, sim, SmootherOptions(use_dvl=False))
    for seed, sim in lakes.items():
        yield no_dvl_row(f"calibrated (seed {CALIBRATION_SEED}, DVL)", seed, sim, calibrated)
    for seed in lakes:
        truth_model = run_scenario("lake-transect", seed=seed, mismatch=False)
        yield no_dvl_row("truth = model", seed, truth_model, SmootherOptions(use_dvl=False))


def lost_row(label: str, seed: int, sim: Simulation) -> str:
    options = SmootherOptions(dvl_outages_s=((SURVEY_LOST_FROM_S, 1.0e6),), compute_marginals=False)
    smoothed = smoothed_with_summary(run_isam2(sim.sensor_data, sim.config, options))
    growth, path = growth_after(smoothed, sim, SURVEY_LOST_FROM_S, 1.0e6)
    status = verdict(smoothed, sim, options.dvl_outages_s)
    return (
        f"| {label} | {seed} | {path:.0f} | {growth:.2f} | {100 * growth / path:.2f} | {status} |"
    )


def table(header: str, rows: Callable[[], Iterator[str]]) -> None:
    print(header)
    print("| " + " | ".join("---" for _ in header.strip("|").split("|")) + " |")
    for row in rows():
        print(row, flush=True)
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    args = parser.parse_args()
    lakes = {seed: run_scenario("lake-transect", seed=seed) for seed in args.seeds}

    def dvl_rows() -> Iterator[str]:
        for seed, sim in lakes.items():
            yield with_dvl_row("lake-transect", seed, sim)
        for seed in args.seeds:
            yield with_dvl_row("survey 30 min", seed, run_scenario("survey", seed=seed))

    table(
        "| scenario | seed | path (m) | smoother RMS (m) | % of path | EKF paper RMS (m) | "
        "ratio | EKF extended RMS (m) | ratio | position NEES (3) | current RMS (m/s) | "
        "verdict (smoother / EKF paper / extended) |",
        dvl_rows,
    )
    table(
        "| seed | growth with surge model (m) | without (m) | ratio | verdict (with / without) |",
        lambda: (outage_row(seed, sim) for seed, sim in lakes.items()),
    )
    table(
        "| model | seed | path (m) | RMS (m) | % of path | final error (m) | position NEES (3) "
        "| verdict |",
        lambda: no_dvl_rows(lakes),
    )

    def lost_rows() -> Iterator[str]:
        for seed in args.seeds:
            yield lost_row("turning current", seed, run_scenario("survey", seed=seed))
        for seed in args.seeds:
            yield lost_row(
                "constant current", seed, run_scenario(CONSTANT_CURRENT_SURVEY, seed=seed)
            )

    table(
        "| survey current | seed | path without DVL (m) | error growth (m) | % of that path "
        "| verdict |",
        lost_rows,
    )


if __name__ == "__main__":
    main()
