"""A synthetic mission (sensor data, estimates with innovations) for report tests.

Built from :func:`tests.report.trajectories.lawnmower`; no simulator needed.
"""

from __future__ import annotations

import numpy as np

from smoother.config.loader import load_config
from smoother.config.model import Config
from smoother.config.packaged import packaged_vehicle_path
from smoother.estimate import Estimate, InnovationLog, InnovationStatus
from smoother.evaluation.reference import TimedReference
from smoother.streams import DvlSamples, ImuSamples, SensorData, ThrusterInputs
from tests.report.trajectories import lawnmower, stamps, yaw_quaternions

DURATION_S = 240.0


def falcon_config() -> Config:
    """The packaged Falcon configuration."""
    return load_config(packaged_vehicle_path("falcon"))


def sensor_data(config: Config, seed: int = 0) -> SensorData:
    """IMU (100 Hz), DVL (8 Hz, 10 % flagged invalid, a 30 s dropout) and thrusters (20 Hz)."""
    rng = np.random.default_rng(seed)
    t_imu = stamps(DURATION_S, 100.0)
    _, _, heading = lawnmower(t_imu)
    yaw_rate = np.gradient(np.unwrap(heading), 0.01)
    omega_b = np.stack([np.zeros_like(yaw_rate), np.zeros_like(yaw_rate), yaw_rate], axis=1)
    R_imu_b = config.sensors.imu.mounting.R_s_b
    imu = ImuSamples(
        t_ns=t_imu,
        f_imu=np.tile(R_imu_b @ np.array([0.0, 0.0, -9.81]), (t_imu.shape[0], 1)),
        omega_imu=omega_b @ R_imu_b.T + rng.normal(0.0, 0.002, size=omega_b.shape),
    )
    t_dvl = stamps(DURATION_S, 8.0)
    t_dvl = t_dvl[(t_dvl - t_dvl[0] < 100e9) | (t_dvl - t_dvl[0] > 130e9)]  # 30 s dropout
    n = t_dvl.shape[0]
    v_dvl = np.tile([0.5, 0.0, 0.0], (n, 1)) + rng.normal(0.0, 0.01, size=(n, 3))
    dvl = DvlSamples(
        t_ns=t_dvl,
        v_dvl=v_dvl,
        cov_dvl=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        valid=rng.random(n) > 0.1,
        altitude=np.full(n, 3.0),
        beam_ranges=np.zeros((n, 0)),
    )
    t_thr = stamps(DURATION_S, 20.0)
    u = np.tile([35.0, 35.0, 35.0, 35.0, 0.0], (t_thr.shape[0], 1))
    return SensorData(
        imu=imu,
        dvl=dvl,
        thrusters=ThrusterInputs(t_ns=t_thr, u=u),
        source="synthetic lawnmower",
    )


def reference(rate_hz: float = 50.0) -> TimedReference:
    """The truth of the synthetic mission with a known constant current."""
    t_ns = stamps(DURATION_S, rate_hz)
    p, v, heading = lawnmower(t_ns)
    return TimedReference(
        t_ns=t_ns,
        p_n=p,
        q_nb_wxyz=yaw_quaternions(heading),
        v_n=v,
        velocity_measured=True,
        c_n=np.tile([0.1, -0.05, 0.0], (t_ns.shape[0], 1)),
        description="synthetic truth",
    )


def _innovations(
    t_ns: np.ndarray, dims: int, rng: np.random.Generator, sensor: str
) -> InnovationLog:
    n = t_ns.shape[0]
    sigma = np.full((n, dims), 0.02)
    innovation = rng.normal(0.0, 0.02, size=(n, dims))
    status = np.full(n, InnovationStatus.FUSED, dtype=np.int8)
    status[::37] = InnovationStatus.GATED
    status[5::23] = InnovationStatus.INVALID
    innovation[status == InnovationStatus.INVALID] = np.nan
    nis = np.sum((innovation / sigma) ** 2, axis=1)
    return InnovationLog(
        sensor=sensor,
        t_ns=t_ns,
        innovation=innovation,
        sigma=sigma,
        nis=nis,
        status=status,
        nis_dof=dims,
    )


def estimates(data: SensorData, seed: int = 0) -> dict[str, Estimate]:
    """Two estimates of the synthetic mission at 10 Hz: a drifting one without current,
    and an accurate one with a current estimate; both log DVL and magnetometer innovations."""
    rng = np.random.default_rng(seed)
    t_ns = stamps(DURATION_S, 10.0)
    n = t_ns.shape[0]
    p, v, heading = lawnmower(t_ns)
    q = yaw_quaternions(heading)
    growth = np.linspace(0.05, 2.0, n)
    drift = np.cumsum(rng.normal(0.0, 0.03, size=(n, 3)), axis=0)
    cov_growing = np.einsum("n,ij->nij", growth**2, np.eye(3))
    assert data.dvl is not None
    logs = {
        "dvl": _innovations(data.dvl.t_ns, 3, rng, "dvl"),
        "mag": _innovations(stamps(DURATION_S, 100.0)[::10], 3, rng, "mag"),
    }
    drifting = Estimate(
        estimator="ekf-kinematic",
        t_ns=t_ns,
        p_n=p + drift,
        q_nb_wxyz=yaw_quaternions(heading + 0.02),
        v_n=v + 0.01,
        v_b=v,
        cov_p_n=cov_growing,
        cov_v_n=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        cov_theta_b=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        innovations=logs,
    )
    accurate = Estimate(
        estimator="isam2",
        t_ns=t_ns,
        p_n=p + rng.normal(0.0, 0.05, size=(n, 3)),
        q_nb_wxyz=q,
        v_n=v,
        v_b=v,
        cov_p_n=np.tile(np.eye(3) * 0.05**2, (n, 1, 1)),
        cov_v_n=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        cov_theta_b=np.tile(np.eye(3) * 1e-4, (n, 1, 1)),
        c_n=np.tile([0.11, -0.04, 0.0], (n, 1)),
        cov_c_n=np.tile(np.eye(3) * 0.01**2, (n, 1, 1)),
        innovations={"dvl": _innovations(data.dvl.t_ns, 3, rng, "dvl")},
    )
    return {"ekf-kinematic": drifting, "isam2": accurate}
