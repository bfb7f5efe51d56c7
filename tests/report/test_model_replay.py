"""The open-loop model replay and the measurement conversions it is compared with."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoother.config.loader import load_config
from smoother.config.packaged import packaged_vehicle_path
from smoother.evaluation.model_replay import (
    DvlBodyVelocity,
    ModelReplay,
    dvl_body_velocity,
    gyro_rates_b,
    replay_model,
    surge_rms_difference,
)
from smoother.sensors import dvl_velocity, gyroscope
from smoother.streams import DvlSamples, ImuSamples, ThrusterInputs
from smoother.vehicle import HydrodynamicModel
from tests.report.trajectories import stamps

FORWARD = np.array(
    [60.0, 60.0, 60.0, 60.0, 0.0]
)  # fwd_port, fwd_stbd, aft_port, aft_stbd, vertical


def test_forward_thrust_settles_at_a_steady_state_of_the_model() -> None:
    config = load_config(packaged_vehicle_path("falcon"))
    t_ns = stamps(40.0, 20.0)
    inputs = ThrusterInputs(t_ns=t_ns, u=np.tile(FORWARD, (t_ns.shape[0], 1)))
    replay = replay_model(config.vehicle, inputs)
    model = HydrodynamicModel(config.vehicle)
    tau = model.thrust_tau(model.thrusters.static_forces(FORWARD), replay.nu_r[-1])
    assert np.abs(model.nu_dot(replay.nu_r[-1], replay.q_nb_wxyz[-1], tau)).max() < 1e-4
    assert replay.nu_r[-1, 0] == pytest.approx(0.69, abs=0.01)  # 0.69 m/s at 60 % input
    assert replay.nu_r[:, 0].max() < replay.nu_r[-1, 0] + 0.01  # no large overshoot from rest
    assert np.max(np.abs(replay.nu_r[:, 5])) < 1e-9  # symmetric thrust: no yaw
    assert np.allclose(np.linalg.norm(replay.q_nb_wxyz, axis=1), 1.0)
    fine = replay_model(config.vehicle, inputs, step_s=0.005)
    assert np.max(np.abs(fine.nu_r - replay.nu_r)) < 1e-4  # RK4 at 0.05 s is converged


def test_differential_thrust_turns_and_rms_difference_of_a_perfect_dvl_is_zero() -> None:
    config = load_config(packaged_vehicle_path("falcon"))
    t_ns = stamps(30.0, 20.0)
    turn = np.array([60.0, -60.0, 60.0, -60.0, 0.0])
    inputs = ThrusterInputs(t_ns=t_ns, u=np.tile(turn, (t_ns.shape[0], 1)))
    replay = replay_model(config.vehicle, inputs)
    assert abs(replay.nu_r[-1, 5]) > 0.1  # a steady yaw rate, rad/s
    same = DvlBodyVelocity(t_ns=replay.t_ns[::3], v_b=replay.nu_r[::3, :3])
    assert surge_rms_difference(replay, same) == pytest.approx(0.0, abs=1e-12)
    shifted = DvlBodyVelocity(t_ns=same.t_ns, v_b=same.v_b + np.array([0.2, 0.0, 0.0]))
    assert surge_rms_difference(replay, shifted) == pytest.approx(0.2)
    outside = DvlBodyVelocity(t_ns=same.t_ns + 10**12, v_b=same.v_b)
    assert math.isnan(surge_rms_difference(replay, outside))
    assert isinstance(replay, ModelReplay)


def test_dvl_and_gyro_back_to_the_body_frame() -> None:
    config = load_config(packaged_vehicle_path("falcon"))
    dvl_spec = config.sensors.dvl
    assert dvl_spec is not None
    rng = np.random.default_rng(4)
    n = 50
    t_imu = stamps(5.0, 100.0)
    omega_b = rng.normal(0.0, 0.3, size=(t_imu.shape[0], 3))
    omega_imu = np.array([gyroscope(w, config.sensors.imu.mounting) for w in omega_b])
    imu = ImuSamples(t_ns=t_imu, f_imu=np.zeros_like(omega_imu), omega_imu=omega_imu)
    assert gyro_rates_b(imu, config) == pytest.approx(omega_b)
    pick = np.sort(rng.choice(t_imu.shape[0], size=n, replace=False))
    v_b = rng.normal(0.0, 0.5, size=(n, 3))
    v_dvl = np.array(
        [dvl_velocity(v, w, dvl_spec.mounting) for v, w in zip(v_b, omega_b[pick], strict=True)]
    )
    valid = np.ones(n, dtype=bool)
    valid[::5] = False
    dvl = DvlSamples(
        t_ns=t_imu[pick] + 1000,  # 1 us after the gyro sample: the nearest one is used
        v_dvl=v_dvl,
        cov_dvl=np.full((n, 3, 3), np.nan),
        valid=valid,
        altitude=np.full(n, 2.0),
        beam_ranges=np.zeros((n, 0)),
    )
    body = dvl_body_velocity(dvl, imu, config)
    assert body.t_ns.shape == (int(valid.sum()),)
    assert body.v_b == pytest.approx(v_b[valid], abs=1e-12)


def test_thruster_lag_delays_the_response_but_not_the_steady_state() -> None:
    import dataclasses

    config = load_config(packaged_vehicle_path("falcon"))
    lagged = dataclasses.replace(
        config.vehicle,
        thrusters=tuple(
            dataclasses.replace(t, time_constant=0.5) for t in config.vehicle.thrusters
        ),
    )
    t_ns = stamps(30.0, 20.0)
    u = np.tile(FORWARD, (t_ns.shape[0], 1))
    u[0] = 0.0  # at rest, then a step at the second input
    inputs = ThrusterInputs(t_ns=t_ns, u=u)
    fast = replay_model(config.vehicle, inputs)
    slow = replay_model(lagged, inputs)
    one_second = 21
    assert slow.nu_r[one_second, 0] < 0.8 * fast.nu_r[one_second, 0]
    assert slow.nu_r[-1, 0] == pytest.approx(fast.nu_r[-1, 0], rel=1e-4)
