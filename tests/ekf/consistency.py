"""Monte Carlo consistency helpers: truth-based initial states, NEES series, chi-square bands."""

from __future__ import annotations

import dataclasses
from functools import cache

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from smoother.config.model import Config, Mounting
from smoother.ekf.attitude import rotvec_error_b
from smoother.ekf.estimators import build_runner
from smoother.ekf.initial import FilterState
from smoother.ekf.settings import EkfSettings
from smoother.ekf.tuning import initial_covariance
from smoother.estimate import Estimate
from smoother.quaternions import multiply
from smoother.simulate import Simulation, run_scenario
from tests.ekf.fixtures import falcon_config
from tests.ekf.noise import add_sensor_noise

FloatArray = NDArray[np.float64]


def imu_at_body_origin(config: Config) -> Config:
    """The configuration with the IMU (and its magnetometer) at the body origin."""
    s = config.sensors
    imu = dataclasses.replace(s.imu, mounting=Mounting())
    return dataclasses.replace(config, sensors=dataclasses.replace(s, imu=imu))


@cache
def perfect_lake_transect(*, imu_at_origin: bool, duration_s: float | None = None) -> Simulation:
    """The lake transect with the truth model and perfect sensors (noise is added per seed)."""
    config = falcon_config()
    if imu_at_origin:
        config = imu_at_body_origin(config)
    return run_scenario(
        "lake-transect",
        seed=0,
        duration_s=duration_s,
        perfect_sensors=True,
        mismatch=False,
        config=config,
    )


def truth_initial_state(
    sim: Simulation, settings: EkfSettings, rng: np.random.Generator
) -> FilterState:
    """Truth at the filter's start, perturbed by a draw from the initial covariance P0.

    Attitude errors are drawn as a body rotation vector; IMU bias estimates start at
    zero (the data's biases are drawn from the turn-on sigmas of the same P0 block).
    """
    runner = build_runner(sim.sensor_data, sim.config, settings)
    lay = runner.layout
    tuning = settings.tuning
    tr = sim.truth.at(np.array([runner.t0_ns]))
    x = np.zeros(lay.n)
    x[lay.p] = tr.p_n[0]
    x[lay.v] = tr.v_b[0]
    x[lay.a] = tr.a_b[0]
    x[lay.omega] = tr.omega_b[0]
    if lay.alpha is not None:
        x[lay.alpha] = tr.omega_dot_b[0]
    depth_sigma = 0.005
    P_true = initial_covariance(
        lay,
        tr.q_nb_wxyz[0],
        sim.config,
        tuning,
        velocity_sigma=tuning.initial_velocity_sigma,
        depth_sigma=depth_sigma,
    )
    x = x + np.sqrt(np.diag(P_true)) * rng.standard_normal(lay.n)
    sigma_theta = np.array([tuning.initial_roll_pitch_sigma] * 2 + [tuning.initial_yaw_sigma])
    dtheta = sigma_theta * rng.standard_normal(3)
    q = multiply(tr.q_nb_wxyz[0], np.r_[1.0, 0.5 * dtheta])
    x[lay.q] = q / np.linalg.norm(q)
    if lay.b_g is not None and lay.b_a is not None:
        x[lay.b_g] = 0.0
        x[lay.b_a] = 0.0
    P0 = initial_covariance(
        lay,
        x[lay.q],
        sim.config,
        tuning,
        velocity_sigma=tuning.initial_velocity_sigma,
        depth_sigma=depth_sigma,
    )
    return FilterState(t_ns=runner.t0_ns, x=x, P=P0)


@dataclasses.dataclass(frozen=True)
class Nees:
    """NEES per output epoch: position, velocity (NED) and attitude (body rotation vector)."""

    position: FloatArray
    velocity: FloatArray
    attitude: FloatArray


def nees(estimate: Estimate, sim: Simulation) -> Nees:
    """NEES of an estimate against the simulation's truth."""
    truth = sim.truth.at(estimate.t_ns)
    e_p = estimate.p_n - truth.p_n
    e_v = estimate.v_n - truth.v_n
    e_th = rotvec_error_b(estimate.q_nb_wxyz, truth.q_nb_wxyz)

    def normalised(e: FloatArray, cov: FloatArray) -> FloatArray:
        w = np.linalg.solve(cov, e[:, :, None])[:, :, 0]
        result: FloatArray = np.einsum("ni,ni->n", e, w)
        return result

    return Nees(
        position=normalised(e_p, estimate.cov_p_n),
        velocity=normalised(e_v, estimate.cov_v_n),
        attitude=normalised(e_th, estimate.cov_theta_b),
    )


def chi2_band(runs: int, dof: int = 3, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided band for the mean of ``runs`` NEES values of ``dof`` degrees of freedom."""
    tail = 0.5 * (1.0 - probability)
    return (
        float(chi2.ppf(tail, dof * runs) / runs),
        float(chi2.ppf(1.0 - tail, dof * runs) / runs),
    )


def monte_carlo(
    sim: Simulation, settings: EkfSettings, seeds: range, *, imu_biases: bool
) -> list[Nees]:
    """NEES series of one filter over noise seeds (same truth, independent noise)."""
    from smoother.ekf.estimators import run_ekf

    out = []
    for seed in seeds:
        data, _ = add_sensor_noise(sim.sensor_data, sim.config, seed, imu_biases=imu_biases)
        noisy = dataclasses.replace(sim, sensor_data=data)
        initial = truth_initial_state(noisy, settings, np.random.default_rng(1000 + seed))
        estimate = run_ekf(data, sim.config, dataclasses.replace(settings, initial=initial))
        out.append(nees(estimate, sim))
    return out


def fraction_inside(series: list[FloatArray], band: tuple[float, float]) -> float:
    """Fraction of epochs whose mean NEES over the runs lies inside ``band``."""
    n = min(s.shape[0] for s in series)
    mean = np.mean([s[:n] for s in series], axis=0)
    return float(np.mean((mean >= band[0]) & (mean <= band[1])))
