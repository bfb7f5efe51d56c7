"""Reproduce the paper's findings on the simulated lake transect (Figs. 4, 5, 6).

Simulates ``lake-transect`` (model mismatch on, realistic sensors), then

- Fig. 4: surge speed of the hydrodynamic model run open loop from the thruster
  inputs (:func:`smoother.evaluation.model_replay.replay_model`) and of the
  hydrodynamic EKF without DVL, against the DVL's surge (eq. 35 inverted);
- Fig. 5: yaw rate of the open-loop model against the gyroscope;
- Fig. 6: top view of the hydrodynamic EKF without DVL and the kinematic EKF with
  DVL against the truth,

writes ``docs/figures/ekf-fig4-surge.png``, ``ekf-fig5-yaw-rate.png``,
``ekf-fig6-top-view.png`` and prints the Markdown tables of docs/results.md.

    python scripts/paper_figures.py --seed 1 --out docs/figures
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

from smoother.ekf.estimators import EXTENDED_GATE_PROBABILITY, run_ekf
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.estimate import Estimate
from smoother.evaluation.model_replay import (
    dvl_body_velocity,
    gyro_rates_b,
    replay_model,
    surge_rms_difference,
)
from smoother.simulate import Simulation, run_scenario

FloatArray = NDArray[np.float64]


def horizontal_errors(estimate: Estimate, sim: Simulation) -> tuple[float, float, float]:
    """(end-point error, RMS error, RMS as % of distance travelled) of the horizontal position."""
    truth = sim.truth.at(estimate.t_ns)
    e = estimate.p_n[:, :2] - truth.p_n[:, :2]
    steps = np.diff(truth.p_n[:, :2], axis=0)
    distance = float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))
    rms = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    return float(np.hypot(*e[-1])), rms, 100.0 * rms / distance


def run(sim: Simulation, kind: FilterKind, *, dvl: bool, extended: bool, smooth: bool) -> Estimate:
    """One EKF variant on the simulated data."""
    settings = EkfSettings(
        kind=kind,
        use_dvl=dvl,
        extended=extended,
        smooth=smooth,
        gate_probability=EXTENDED_GATE_PROBABILITY if extended else None,
    )
    return run_ekf(sim.sensor_data, sim.config, settings)


def seconds(t_ns: NDArray[np.int64], t0_ns: int) -> FloatArray:
    """Seconds since ``t0_ns``."""
    return (np.asarray(t_ns) - t0_ns).astype(np.float64) * 1e-9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    sim = run_scenario("lake-transect", seed=args.seed, mismatch=True)
    data, config = sim.sensor_data, sim.config
    assert data.thrusters is not None and data.dvl is not None
    t0 = int(data.imu.t_ns[0])

    # --- Figs. 4 and 5: the model open loop against the DVL and the gyroscope
    replay = replay_model(config.vehicle, data.thrusters)
    dvl_v = dvl_body_velocity(data.dvl, data.imu, config)
    hydro = run(sim, FilterKind.HYDRODYNAMIC, dvl=False, extended=False, smooth=False)
    hydro_extended = run(sim, FilterKind.HYDRODYNAMIC, dvl=False, extended=True, smooth=False)
    kinematic = run(sim, FilterKind.KINEMATIC, dvl=True, extended=False, smooth=False)
    surge_rms_model = surge_rms_difference(replay, dvl_v)

    def surge_rms(estimate: Estimate) -> float:
        u = np.interp(dvl_v.t_ns.astype(float), estimate.t_ns.astype(float), estimate.v_b[:, 0])
        inside = (dvl_v.t_ns >= estimate.t_ns[0]) & (dvl_v.t_ns <= estimate.t_ns[-1])
        return float(np.sqrt(np.mean((u[inside] - dvl_v.v_b[inside, 0]) ** 2)))

    gyro_r = gyro_rates_b(data.imu, config)[:, 2]
    r_model = np.interp(data.imu.t_ns.astype(float), replay.t_ns.astype(float), replay.nu_r[:, 5])
    yaw_rate_rms = float(np.sqrt(np.mean((r_model - gyro_r) ** 2)))

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(seconds(dvl_v.t_ns, t0), dvl_v.v_b[:, 0], ".", ms=2, color="tab:blue", label="DVL")
    ax.plot(seconds(replay.t_ns, t0), replay.nu_r[:, 0], color="tab:red", label="model, open loop")
    for estimate, color, mode in (
        (hydro, "tab:orange", "paper"),
        (hydro_extended, "tab:purple", "extended"),
    ):
        ax.plot(
            seconds(estimate.t_ns, t0),
            estimate.v_b[:, 0],
            color=color,
            lw=1,
            label=f"hydrodynamic EKF, no DVL ({mode} mode)",
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("surge u [m/s]")
    ax.set_title(f"Fig. 4: surge speed (RMS model - DVL {surge_rms_model:.3f} m/s)")
    ax.legend(loc="center right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out / "ekf-fig4-surge.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(9, 3.6))
    ax.plot(seconds(data.imu.t_ns, t0), gyro_r, color="tab:blue", lw=0.6, label="gyroscope")
    ax.plot(seconds(replay.t_ns, t0), replay.nu_r[:, 5], color="tab:red", label="model, open loop")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("yaw rate r [rad/s]")
    ax.set_title(f"Fig. 5: yaw rate (RMS model - gyro {yaw_rate_rms:.3f} rad/s)")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out / "ekf-fig5-yaw-rate.png", dpi=120)
    plt.close(fig)

    # --- Fig. 6: top view
    fig, ax = plt.subplots(figsize=(6, 6.5))
    truth = sim.truth
    ax.plot(truth.p_n[:, 1], truth.p_n[:, 0], color="tab:blue", label="truth")
    ax.plot(hydro.p_n[:, 1], hydro.p_n[:, 0], color="tab:red", label="hydrodynamic EKF, no DVL")
    ax.plot(
        kinematic.p_n[:, 1], kinematic.p_n[:, 0], color="tab:green", label="kinematic EKF, with DVL"
    )
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal")
    ax.set_title("Fig. 6: top view (paper mode)")
    ax.legend(loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.out / "ekf-fig6-top-view.png", dpi=120)
    plt.close(fig)

    print(f"lake-transect, seed {args.seed}, model mismatch on, realistic sensors\n")
    print("| model vs sensor | RMS difference |")
    print("| --- | --- |")
    print(f"| surge, open-loop model vs DVL (Fig. 4) | {surge_rms_model:.3f} m/s |")
    print(
        f"| surge, hydrodynamic EKF without DVL vs DVL, paper mode | {surge_rms(hydro):.3f} m/s |"
    )
    print(
        "| surge, hydrodynamic EKF without DVL vs DVL, extended mode | "
        f"{surge_rms(hydro_extended):.3f} m/s |"
    )
    print(f"| yaw rate, open-loop model vs gyroscope (Fig. 5) | {yaw_rate_rms:.3f} rad/s |")
    print()
    print("| estimator | mode | DVL | end-point error [m] | RMS error [m] | RMS / distance |")
    print("| --- | --- | --- | --- | --- | --- |")
    for extended in (False, True):
        for kind, dvl in (
            (FilterKind.KINEMATIC, True),
            (FilterKind.HYDRODYNAMIC, False),
            (FilterKind.HYDRODYNAMIC, True),
        ):
            for smooth in (False, True):
                estimate = run(sim, kind, dvl=dvl, extended=extended, smooth=smooth)
                end, rms, percent = horizontal_errors(estimate, sim)
                print(
                    f"| {estimate.estimator} | {'extended' if extended else 'paper'} | "
                    f"{'yes' if dvl else 'no'} | {end:.2f} | {rms:.2f} | {percent:.2f} % |"
                )
    kinematic_no_dvl = run(sim, FilterKind.KINEMATIC, dvl=False, extended=True, smooth=False)
    end, rms, percent = horizontal_errors(kinematic_no_dvl, sim)
    shown = "diverges" if not math.isfinite(rms) or rms > 1e3 else f"{rms:.1f} m"
    print(f"\nkinematic EKF without DVL (extended): RMS {shown}, end-point {end:.1f} m")


if __name__ == "__main__":
    main()
