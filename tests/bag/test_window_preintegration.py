"""The compiled window preintegration against a direct integration, and its bias Jacobians
against central differences."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.bag.window_preintegration import preintegrate_windows, rebiased, step_means
from smoother.rotations import so3_exp, so3_log

RATE_HZ = 100.0


def _recording(seed: int, n: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t_ns = np.round(np.arange(n) * 1e9 / RATE_HZ + rng.uniform(-1e6, 1e6, n)).astype(np.int64)
    omega = 0.3 * np.sin(np.linspace(0.0, 6.0, n))[:, None] * rng.normal(size=3)
    f = np.array([0.0, 0.0, -9.81]) + 0.5 * rng.normal(size=(n, 3))
    return np.sort(t_ns), omega, f


def _direct(
    t_ns: np.ndarray, omega: np.ndarray, f: np.ndarray, *, start: int, local: int, partial: float
) -> tuple[np.ndarray, np.ndarray]:
    """R_0j and F_0j step by step with so3_exp (the definition)."""
    R, F = np.eye(3), np.zeros(3)
    dt = np.diff(t_ns) * 1e-9
    for k in range(start, start + local):
        F = F + R @ f[k] * dt[k]
        R = R @ so3_exp(omega[k] * dt[k])
    i = start + local
    return R @ so3_exp(omega[i] * partial), F + R @ f[i] * partial


def _pairs() -> dict[str, np.ndarray]:
    return {
        "starts": np.array([0, 100, 150], dtype=np.int64),
        "pair_window": np.array([0, 0, 0, 1, 1, 2], dtype=np.int64),
        "pair_local": np.array([0, 7, 120, 3, 3, 200], dtype=np.int64),
        "pair_partial_s": np.array([0.004, 0.0, 0.009, 0.001, 0.006, 0.005]),
    }


def test_the_readouts_are_the_direct_integration() -> None:
    t_ns, omega, f = _recording(1)
    pairs = _pairs()
    R, F, *_ = preintegrate_windows(t_ns, omega, f, **pairs)
    for p in range(pairs["pair_window"].shape[0]):
        start = int(pairs["starts"][pairs["pair_window"][p]])
        R_ref, F_ref = _direct(
            t_ns,
            omega,
            f,
            start=start,
            local=int(pairs["pair_local"][p]),
            partial=float(pairs["pair_partial_s"][p]),
        )
        np.testing.assert_allclose(R[p], R_ref, atol=1e-12)
        np.testing.assert_allclose(F[p], F_ref, atol=1e-12)


@pytest.mark.parametrize("axis", range(3))
def test_the_bias_jacobians_are_central_differences(axis: int) -> None:
    """A = d log(R0^T R(b_g)) / d b_g, B = dF/d b_g, C = dF/d b_a, with the bias removed
    from the samples (omega - b_g, f - b_a)."""
    t_ns, omega, f = _recording(2)
    pairs = _pairs()
    _, _, A, B, C = preintegrate_windows(t_ns, omega, f, **pairs)
    h = 1e-6
    step = np.zeros(3)
    step[axis] = h
    R_p, F_p, *_ = preintegrate_windows(t_ns, omega - step, f, **pairs)
    R_m, F_m, *_ = preintegrate_windows(t_ns, omega + step, f, **pairs)
    for p in range(R_p.shape[0]):
        d_log = so3_log(R_m[p].T @ R_p[p]) / (2 * h)
        np.testing.assert_allclose(d_log, A[p][:, axis], atol=1e-6)
    np.testing.assert_allclose((F_p - F_m) / (2 * h), B[:, :, axis], atol=1e-6)
    _, F_pa, *_ = preintegrate_windows(t_ns, omega, f - step, **pairs)
    _, F_ma, *_ = preintegrate_windows(t_ns, omega, f + step, **pairs)
    np.testing.assert_allclose((F_pa - F_ma) / (2 * h), C[:, :, axis], atol=1e-6)


def test_unsorted_pairs_are_refused() -> None:
    t_ns, omega, f = _recording(3)
    pairs = _pairs()
    pairs["pair_local"] = pairs["pair_local"][::-1].copy()
    with pytest.raises(ValueError, match="sorted"):
        preintegrate_windows(t_ns, omega, f, **pairs)


def test_rebiased_is_the_reintegration_to_first_order() -> None:
    """A bias change of 0.1 deg/s and 0.01 m/s^2 applied through the Jacobians agrees with
    integrating the changed samples to second order: over windows of up to 2 s the rotation
    within 1e-5 rad and the velocity within 2e-4 m/s (half the square of the 3.5 mrad the
    bias turns, times gravity and the window)."""
    t_ns, omega, f = _recording(4)
    pairs = _pairs()
    R0, F0, A, B, C = preintegrate_windows(t_ns, omega, f, **pairs)
    delta_g, delta_a = np.deg2rad([0.1, -0.1, 0.05]), np.array([0.01, -0.005, 0.008])
    R, F = rebiased(R0, F0, A, B, C, delta_g=delta_g, delta_a=delta_a)
    R_ref, F_ref, *_ = preintegrate_windows(t_ns, omega - delta_g, f - delta_a, **pairs)
    for p in range(R.shape[0]):
        assert np.linalg.norm(so3_log(R_ref[p].T @ R[p])) < 1e-5
    np.testing.assert_allclose(F, F_ref, atol=2e-4)
    moved = max(np.linalg.norm(so3_log(R0[p].T @ R_ref[p])) for p in range(R.shape[0]))
    assert moved > 1e-3  # the change itself is not negligible


def test_each_window_has_its_own_bias() -> None:
    """A window's bias removed inside the integration equals integrating its samples minus
    that bias (the same sample corrected differently by two windows)."""
    t_ns, omega, f = _recording(5)
    pairs = _pairs()
    gyro_bias = np.array([[0.01, -0.02, 0.005], [0.0, 0.03, -0.01], [-0.02, 0.0, 0.02]])
    accel_bias = np.array([[0.1, 0.0, -0.2], [0.05, -0.1, 0.0], [0.0, 0.2, 0.1]])
    R, F, A, B, C = preintegrate_windows(
        t_ns, omega, f, **pairs, gyro_bias=gyro_bias, accel_bias=accel_bias
    )
    for w in range(3):
        ref = preintegrate_windows(t_ns, omega - gyro_bias[w], f - accel_bias[w], **pairs)
        at = pairs["pair_window"] == w
        for got, expected in zip((R, F, A, B, C), ref, strict=True):
            np.testing.assert_allclose(got[at], expected[at], atol=1e-12)


def test_rebiased_takes_a_change_per_pair() -> None:
    t_ns, omega, f = _recording(6)
    pairs = _pairs()
    R0, F0, A, B, C = preintegrate_windows(t_ns, omega, f, **pairs)
    delta_g = np.deg2rad([[0.1, 0.0, 0.0]] * 3 + [[0.0, -0.1, 0.05]] * 3)
    delta_a = np.array([[0.01, 0.0, 0.0]] * 3 + [[0.0, 0.0, -0.01]] * 3)
    R, F = rebiased(R0, F0, A, B, C, delta_g=delta_g, delta_a=delta_a)
    for p in (0, 5):
        R_p, F_p = rebiased(R0, F0, A, B, C, delta_g=delta_g[p], delta_a=delta_a[p])
        np.testing.assert_allclose(R[p], R_p[p], atol=1e-15)
        np.testing.assert_allclose(F[p], F_p[p], atol=1e-15)


def test_step_means_integrate_a_changing_rate_to_second_order() -> None:
    """A pitch rate growing linearly (0.13 rad/s in 10 s) at 100 Hz, and gravity seen by a
    vehicle at rest otherwise: the samples held over their steps lag the pitch by half a
    step times the rate (0.65 mrad) and tilt gravity accordingly; the step means follow it
    within 1e-6 rad and 0.1 mm/s."""
    n = 1001
    t_ns = np.arange(n, dtype=np.int64) * 10_000_000
    t = t_ns * 1e-9
    rate = 0.013 * t
    omega = np.column_stack([np.zeros(n), rate, np.zeros(n)])
    pitch = 0.0065 * t**2
    f = np.column_stack([9.81 * np.sin(pitch), np.zeros(n), -9.81 * np.cos(pitch)])
    pairs = {
        "starts": np.array([0], dtype=np.int64),
        "pair_window": np.array([0], dtype=np.int64),
        "pair_local": np.array([n - 1], dtype=np.int64),
        "pair_partial_s": np.array([0.0]),
    }
    expected = so3_exp(np.array([0.0, pitch[-1], 0.0]))
    R_held, F_held, *_ = preintegrate_windows(t_ns, omega, f, **pairs)
    R_mean, F_mean, *_ = preintegrate_windows(t_ns, *step_means(t_ns, omega, f), **pairs)
    assert np.linalg.norm(so3_log(expected.T @ R_held[0])) > 5e-4
    assert np.linalg.norm(so3_log(expected.T @ R_mean[0])) < 1e-6
    # at rest in the start frame, the integrated specific force is minus gravity's integral
    np.testing.assert_allclose(F_mean[0], [0.0, 0.0, -9.81 * t[-1]], atol=1e-4)
    assert abs(F_held[0][0]) > 1e-3
