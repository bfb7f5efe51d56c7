"""Time the evaluation and the report of a long mission (run by hand, not in tests).

    python scripts/bench_report.py --scenario survey --duration 3600 --estimates 7

Simulates the mission in memory (no bag), makes ``--estimates`` trajectories
from the truth at 10 Hz (position noise and a slow drift, covariances,
DVL and magnetometer innovation logs, a current for every other one), then
times, each on its own: the metrics of all estimates, the open-loop model
replay, drawing the figures and writing the HTML. Prints the times, the
report's size and the peak resident memory of the process.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from smoother.estimate import Estimate, InnovationLog, InnovationStatus, decimation_mask
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.model_replay import replay_model
from smoother.evaluation.reference import TimedReference
from smoother.report.content import ReportInputs, build_content, evaluate_all
from smoother.report.html import write_report_html
from smoother.simulate import run_scenario
from smoother.streams import SensorData


def synthetic_estimates(
    reference: TimedReference, data: SensorData, count: int, seed: int
) -> dict[str, Estimate]:
    """``count`` plausible estimates of the mission: truth plus noise and drift, at 10 Hz."""
    rng = np.random.default_rng(seed)
    rows = decimation_mask(reference.t_ns, 10.0)
    t_ns = reference.t_ns[rows]
    n = t_ns.shape[0]
    out: dict[str, Estimate] = {}
    for k in range(count):
        drift = np.cumsum(rng.normal(0.0, 0.002 * (k + 1), size=(n, 3)), axis=0)
        sigma = 0.05 + 0.01 * (k + 1) * np.sqrt(np.arange(n) / 10.0)
        cov = np.einsum("n,ij->nij", sigma**2, np.eye(3))
        logs: dict[str, InnovationLog] = {}
        for sensor, stamps in (
            ("dvl", data.dvl.t_ns if data.dvl else None),
            ("mag", data.imu.t_ns),
        ):
            if stamps is None:
                continue
            m = stamps.shape[0]
            status = np.where(rng.random(m) < 0.01, InnovationStatus.GATED, InnovationStatus.FUSED)
            innovation = rng.normal(0.0, 1.0, size=(m, 3))
            logs[sensor] = InnovationLog(
                sensor=sensor,
                t_ns=stamps,
                innovation=innovation,
                sigma=np.ones((m, 3)),
                nis=np.sum(innovation**2, axis=1),
                status=status.astype(np.int8),
                nis_dof=3,
            )
        with_current = k % 2 == 1 and reference.c_n is not None
        name = f"estimate-{k + 1}"
        out[name] = Estimate(
            estimator=name,
            t_ns=t_ns,
            p_n=reference.p_n[rows] + drift,
            q_nb_wxyz=reference.q_nb_wxyz[rows],
            v_n=reference.v_n[rows],
            v_b=reference.v_n[rows],
            cov_p_n=cov,
            cov_v_n=cov * 1e-2,
            cov_theta_b=cov * 1e-4,
            c_n=reference.c_n[rows] + 0.01 if with_current and reference.c_n is not None else None,
            cov_c_n=cov * 1e-3 if with_current else None,
            innovations=logs,
        )
    return out


def main() -> None:
    """Command line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="survey")
    parser.add_argument("--duration", type=float, default=3600.0, help="mission length, s")
    parser.add_argument("--estimates", type=int, default=7, help="number of estimates")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    started = time.perf_counter()
    sim = run_scenario(args.scenario, seed=args.seed, duration_s=args.duration)
    simulated_s = time.perf_counter() - started
    reference = TimedReference.from_truth(sim.truth)
    data = sim.sensor_data
    estimates = synthetic_estimates(reference, data, args.estimates, args.seed)
    inputs = ReportInputs.collect(["(in memory)"], None, reference=reference.description)

    clock = time.perf_counter()
    evaluate_all(estimates, reference, Alignment.NONE)
    metrics_s = time.perf_counter() - clock
    if data.thrusters is None:
        raise SystemExit("the scenario has no thruster inputs")
    clock = time.perf_counter()
    replay_model(sim.config.vehicle, data.thrusters)
    replay_s = time.perf_counter() - clock
    clock = time.perf_counter()
    content = build_content(
        estimates, reference=reference, data=data, config=sim.config, inputs=inputs
    )
    content_s = time.perf_counter() - clock
    with tempfile.TemporaryDirectory() as folder:
        clock = time.perf_counter()
        path = write_report_html(Path(folder), content)
        html_s = time.perf_counter() - clock
        size_mb = path.stat().st_size / 1e6
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(
        f"{args.scenario} {args.duration:.0f} s, {args.estimates} estimates at 10 Hz "
        f"(simulated in {simulated_s:.1f} s)\n"
        f"  metrics of all estimates       {metrics_s:6.2f} s\n"
        f"  model replay (open loop)       {replay_s:6.2f} s\n"
        f"  evaluation, replay and figures {content_s:6.2f} s\n"
        f"  HTML                           {html_s:6.2f} s ({size_mb:.1f} MB)\n"
        f"  peak RSS                       {peak_mb:6.0f} MB"
    )


if __name__ == "__main__":
    main()
