"""With perfect sensors every recorded value is the measurement model applied to the truth."""

from __future__ import annotations

import numpy as np

from smoother import quaternions
from smoother.rotations import R_to_quat_wxyz, quat_wxyz_to_R
from smoother.simulate import Simulation
from tests.rotation_helpers import so3_exp


def _strapdown(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """Integrate the recorded IMU from the true initial state (lever arm handled).

    Attitude: rotation-vector update with the mean rate and the coning term;
    velocity and position: trapezoid (position with the dt^2/12 correction).
    The lever-arm terms use the angular acceleration from central differences
    of the gyro. Returns the IMU stamps and the positions of the body origin.
    """
    imu = sim.sensor_data.imu
    spec = sim.config.sensors.imu
    R_b_imu = spec.mounting.R_b_s
    t_b = spec.mounting.t_b_s
    g_n = np.array([0.0, 0.0, sim.config.vehicle.gravity])
    dt = 1.0 / spec.rate_hz
    omega_b = imu.omega_imu @ R_b_imu.T
    f_b = imu.f_imu @ R_b_imu.T
    omega_dot_b = np.gradient(omega_b, dt, axis=0)

    def accel_n(q: np.ndarray, k: int) -> np.ndarray:
        R_nb = quat_wxyz_to_R(q)
        w = omega_b[k]
        a_b = f_b[k] + R_nb.T @ g_n - np.cross(w, np.cross(w, t_b)) - np.cross(omega_dot_b[k], t_b)
        return np.asarray(R_nb @ a_b, dtype=float)

    start = sim.truth.at(imu.t_ns[:1])
    q, v, p = start.q_nb_wxyz[0], start.v_n[0], start.p_n[0]
    a = accel_n(q, 0)
    positions = [p]
    for k in range(len(imu) - 1):
        w0, w1 = omega_b[k], omega_b[k + 1]
        phi = 0.5 * (w0 + w1) * dt + np.cross(w0, w1) * dt * dt / 12.0
        q = quaternions.multiply(q, R_to_quat_wxyz(so3_exp(phi)))
        q = q / np.linalg.norm(q)
        a_next = accel_n(q, k + 1)
        v_next = v + 0.5 * dt * (a + a_next)
        p = p + 0.5 * dt * (v + v_next) + dt * dt / 12.0 * (a - a_next)
        v, a = v_next, a_next
        positions.append(p)
    return imu.t_ns, np.array(positions)


def test_strapdown_of_the_recorded_imu_tracks_the_truth(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    t_ns, positions = _strapdown(sim)
    assert (t_ns[-1] - t_ns[0]) * 1e-9 > 59.0
    error = np.linalg.norm(positions - sim.truth.at(t_ns).p_n, axis=1)
    travelled = np.sum(np.linalg.norm(np.diff(sim.truth.p_n, axis=0), axis=1))
    assert travelled > 15.0  # the vehicle moved and turned
    assert error.max() < 0.05


def test_dvl_is_eq35_applied_to_the_truth(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    dvl = sim.sensor_data.dvl
    assert dvl is not None and len(dvl) > 400
    mounting = sim.config.sensors.dvl.mounting  # type: ignore[union-attr]
    truth = sim.truth.at(dvl.t_ns)
    expected = (truth.v_b + np.cross(truth.omega_b, mounting.t_b_s)) @ mounting.R_s_b.T
    assert np.abs(dvl.v_dvl - expected).max() < 1e-6
    assert np.all(dvl.valid)
    assert np.max(np.linalg.norm(expected, axis=1)) > 0.3  # a moving vehicle


def test_dvl_instants_are_irregular_around_the_nominal_rate(perfect_transect: Simulation) -> None:
    dvl = perfect_transect.sensor_data.dvl
    assert dvl is not None
    periods = np.diff(dvl.t_ns) * 1e-9
    assert abs(np.mean(periods) - 0.125) < 0.005
    assert np.std(periods) > 0.003


def test_magnetometer_is_the_field_in_body_axes(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    mag = sim.sensor_data.mag
    spec = sim.config.sensors.mag
    assert mag is not None and spec is not None
    R_nb = quaternions.to_rotation_matrices(sim.truth.at(mag.t_ns).q_nb_wxyz)
    expected = np.einsum("nji,j->ni", R_nb, spec.field_n) @ spec.mounting.R_s_b.T
    assert np.abs(mag.m_mag - expected).max() < 1e-15
    assert np.linalg.norm(spec.field_n) > 4e-5  # tesla: the Lake Vaettern field


def test_depth_is_the_true_depth_of_the_sensor(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    depth = sim.sensor_data.depth
    spec = sim.config.sensors.depth
    assert depth is not None and spec is not None
    truth = sim.truth.at(depth.t_ns)
    R_nb = quaternions.to_rotation_matrices(truth.q_nb_wxyz)
    expected = truth.p_n[:, 2] + (R_nb @ spec.mounting.t_b_s)[:, 2]
    assert np.abs(depth.depth - expected).max() < 1e-9


def test_gyro_is_the_true_rate_at_the_imu_instants(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    imu = sim.sensor_data.imu
    truth = sim.truth.at(imu.t_ns)
    expected = truth.omega_b @ sim.config.sensors.imu.mounting.R_s_b.T
    assert np.abs(imu.omega_imu - expected).max() < 1e-15
    on_grid = np.isin(imu.t_ns, sim.truth.t_ns)
    assert np.all(on_grid)


def test_thruster_inputs_are_the_commands_held_by_the_truth(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    inputs = sim.sensor_data.thrusters
    assert inputs is not None
    assert np.all(np.diff(inputs.t_ns) == 50_000_000)  # 20 Hz commands
    held = sim.truth.at(inputs.t_ns).inputs
    assert np.array_equal(held, inputs.u)
    assert np.abs(inputs.u).max() <= 90.0  # the Falcon saturates at 90 %
    assert np.ptp(inputs.u) > 10.0


def test_perfect_sensors_have_no_delays(perfect_transect: Simulation) -> None:
    sim = perfect_transect
    assert sim.config.topics["thrusters"].time_offset_ns == 0
    assert sim.info["transport_delays_s"]["dvl"] == [0.0, 0.0]
    assert sim.info["imu"]["gyro_bias_turn_on_rad_s"] == [0.0, 0.0, 0.0]
    assert sim.info["dvl"]["scale_error"] == 0.0


def test_quaternions_stay_unit(perfect_transect: Simulation) -> None:
    norms = np.linalg.norm(perfect_transect.truth.q_nb_wxyz, axis=1)
    assert np.abs(norms - 1.0).max() < 1e-12
