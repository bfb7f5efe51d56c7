"""Measurements brought to keyframe instants: IMU preparation, held signals, magnetometer, depth."""

from __future__ import annotations

import numpy as np

from smoother.config.model import Mounting
from smoother.graph.measurements import (
    HeldSignal,
    gyro_at,
    keyframe_depths,
    keyframe_headings,
    prepare_imu,
)
from smoother.rotations import rpy_to_R
from smoother.streams import DepthSamples, ImuSamples, MagSamples

S = 1_000_000_000
MS = 1_000_000


def _imu(omega: np.ndarray, t_ns: np.ndarray, f: np.ndarray | None = None) -> ImuSamples:
    return ImuSamples(
        t_ns=t_ns, f_imu=np.zeros((len(t_ns), 3)) if f is None else f, omega_imu=omega
    )


def test_held_signal_integral_and_mean_follow_the_hold():
    hold = np.array([0, 100, 250], dtype=np.int64) * MS
    values = np.array([[1.0], [3.0], [-2.0]])
    signal = HeldSignal(hold, values)
    query = np.array([50, 100, 200, 300], dtype=np.int64) * MS
    expected = [0.05, 0.1, 0.1 + 0.3, 0.1 + 0.45 - 0.1]
    np.testing.assert_allclose(signal.integral(query)[:, 0], expected, atol=1e-12)
    edges = np.array([0, 100, 300], dtype=np.int64) * MS
    np.testing.assert_allclose(signal.mean(edges)[:, 0], [1.0, (0.45 - 0.1) / 0.2])


def test_imu_samples_hold_over_the_period_centred_on_their_stamps():
    t = np.array([0, 10, 20, 30], dtype=np.int64) * MS
    imu = prepare_imu(_imu(np.zeros((4, 3)), t), Mounting(), window_s=0.02)
    np.testing.assert_array_equal(imu.hold_t_ns, np.array([-5, 5, 15, 25]) * MS)
    omega = np.column_stack([np.arange(4.0), np.zeros(4), np.zeros(4)])
    series = prepare_imu(_imu(omega, t), Mounting(), window_s=0.02)
    np.testing.assert_allclose(gyro_at(series, np.array([15 * MS]))[0], [1.5, 0.0, 0.0])


def test_euler_lever_arm_term_is_removed_from_the_specific_force():
    """Constant angular acceleration about z: f_imu holds alpha x t_b; the correction removes it."""
    alpha = np.array([0.0, 0.0, 0.8])  # rad/s^2
    mounting = Mounting(R_b_s=rpy_to_R(0.1, -0.2, 0.7), t_b_s=np.array([0.3, -0.1, 0.2]))
    t = np.arange(0, 2 * S, 10 * MS, dtype=np.int64)
    omega_b = np.outer(t * 1e-9, alpha)
    euler_b = np.cross(alpha, mounting.t_b_s)
    R_imu_b = mounting.R_b_s.T
    f_imu = np.tile(R_imu_b @ euler_b, (len(t), 1))
    imu = prepare_imu(_imu(omega_b @ R_imu_b.T, t, f_imu), mounting, window_s=0.1)
    np.testing.assert_allclose(imu.f_imu, 0.0, atol=1e-9)


def test_field_is_predicted_to_the_keyframe_through_the_gyro():
    """A vehicle yawing at 1 rad/s: samples up to 50 ms off the keyframe rotate back exactly."""
    rate = 1.0
    t = np.arange(0, 2 * S, 10 * MS, dtype=np.int64)
    omega = np.tile([0.0, 0.0, rate], (len(t), 1))
    m_n = np.array([15.7e-6, 1.1e-6, 48e-6])
    yaw = rate * t * 1e-9
    R_nb = np.array([rpy_to_R(0.0, 0.0, y) for y in yaw])
    field_mag = np.einsum("nji,j->ni", R_nb, m_n)  # R_bn m_n, magnetometer = body frame
    mag = MagSamples(t_ns=t, m_mag=field_mag)
    gyro = HeldSignal(prepare_imu(_imu(omega, t), Mounting(), 0.02).hold_t_ns, omega)
    keyframes = np.array([500 * MS + 3 * MS, 1 * S + 50 * MS], dtype=np.int64)
    headings = keyframe_headings(
        keyframes,
        mag,
        field_mag=field_mag,
        R_b_mag=np.eye(3),
        R_b_imu=np.eye(3),
        gyro=gyro,
        window_s=0.1,
    )
    assert headings.count.tolist() == [10, 11]
    for k, t_k in enumerate(keyframes):
        expected = rpy_to_R(0.0, 0.0, rate * t_k * 1e-9).T @ m_n
        np.testing.assert_allclose(headings.field_b[k], expected, rtol=1e-9, atol=1e-15)


def test_depth_interpolated_only_with_support_on_both_sides():
    t = np.array([0, 100, 200, 1200], dtype=np.int64) * MS
    depth = DepthSamples(t_ns=t, depth=np.array([1.0, 2.0, 3.0, 4.0]))
    keyframes = np.array([50, 200, 750, 1300], dtype=np.int64) * MS
    result = keyframe_depths(keyframes, depth, max_gap_s=0.5)
    np.testing.assert_allclose(result[:2], [1.5, 3.0])
    assert np.isnan(result[2]) and np.isnan(result[3])
