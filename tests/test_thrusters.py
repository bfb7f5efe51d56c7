"""Thruster force curves (eq. 20), saturation, lag and allocation (eqs. 21-23)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.config.model import Thruster
from smoother.errors import ConfigError
from smoother.thrusters import ThrusterBank, force_curve, force_curve_derivative
from tests.vehicle_fixtures import (
    BLUEROV2_FORCE_COEFFICIENTS,
    FALCON_FORCE_COEFFICIENTS,
    bluerov2_vehicle,
    falcon_vehicle,
)

PRINTED_EQ20_COEFFICIENTS = (0.32, -0.16, 2.98e-4)


def test_falcon_curve_gives_127_newton_at_90_percent() -> None:
    assert float(force_curve(FALCON_FORCE_COEFFICIENTS, np.array(90.0))) == pytest.approx(
        126.97, abs=0.01
    )
    assert float(force_curve(FALCON_FORCE_COEFFICIENTS, np.array(-90.0))) == pytest.approx(
        -126.97, abs=0.01
    )


def test_printed_eq20_coefficient_is_the_transcription_error() -> None:
    assert float(force_curve(PRINTED_EQ20_COEFFICIENTS, np.array(90.0))) == pytest.approx(
        -1050.0, abs=1.0
    )


def test_falcon_curve_is_monotonic_up_to_saturation() -> None:
    u = np.linspace(0.0, 90.0, 9001)
    assert np.all(np.diff(force_curve(FALCON_FORCE_COEFFICIENTS, u)) > 0.0)
    assert np.all(force_curve_derivative(FALCON_FORCE_COEFFICIENTS, u) > 0.0)


def test_bluerov2_curve_gives_30_4_newton_at_full_input() -> None:
    assert float(force_curve(BLUEROV2_FORCE_COEFFICIENTS, np.array(1.0))) == pytest.approx(
        30.4, abs=1e-9
    )
    u = np.linspace(-1.0, 1.0, 201)
    np.testing.assert_allclose(
        force_curve(BLUEROV2_FORCE_COEFFICIENTS, -u),
        -force_curve(BLUEROV2_FORCE_COEFFICIENTS, u),
        atol=1e-12,
    )


def test_force_curve_keeps_the_input_shape() -> None:
    u = np.arange(12.0).reshape(3, 4) - 6.0
    assert force_curve(FALCON_FORCE_COEFFICIENTS, u).shape == (3, 4)


@pytest.mark.parametrize("coefficients", [FALCON_FORCE_COEFFICIENTS, BLUEROV2_FORCE_COEFFICIENTS])
def test_force_curve_derivative_matches_central_differences(
    coefficients: tuple[float, ...],
) -> None:
    scale = 90.0 if coefficients is FALCON_FORCE_COEFFICIENTS else 1.0
    u = scale * np.array([-0.93, -0.41, -0.05, 0.0, 0.07, 0.38, 0.88])
    h = 1e-6 * scale
    numerical = (force_curve(coefficients, u + h) - force_curve(coefficients, u - h)) / (2 * h)
    # At u = 0 the even terms sign(u)|u|^k leave an O(h) central-difference error.
    np.testing.assert_allclose(
        force_curve_derivative(coefficients, u), numerical, rtol=1e-7, atol=1e-5
    )


def test_static_forces_saturate_beyond_90_percent() -> None:
    bank = ThrusterBank(falcon_vehicle().thrusters)
    f_90 = float(force_curve(FALCON_FORCE_COEFFICIENTS, np.array(90.0)))
    u = np.array([[90.0, 95.0, 100.0, 250.0, -100.0], [45.0, -45.0, 0.0, -90.0, -91.0]])
    forces = bank.static_forces(u)
    np.testing.assert_allclose(forces[0], [f_90, f_90, f_90, f_90, -f_90])
    np.testing.assert_allclose(
        forces[1],
        force_curve(FALCON_FORCE_COEFFICIENTS, np.array([45.0, -45.0, 0.0, -90.0, -90.0])),
    )


def test_static_forces_clip_to_the_input_range_first() -> None:
    thruster = dataclasses.replace(falcon_vehicle().thrusters[0], input_min=-50.0)
    bank = ThrusterBank([thruster])
    np.testing.assert_allclose(
        bank.static_forces(np.array([-80.0])),
        force_curve(FALCON_FORCE_COEFFICIENTS, np.array([-50.0])),
    )
    np.testing.assert_allclose(bank.clipped_inputs(np.array([[-80.0], [95.0]])), [[-50.0], [90.0]])


def test_allocation_columns_are_direction_and_moment() -> None:
    vehicle = bluerov2_vehicle()
    bank = ThrusterBank(vehicle.thrusters)
    assert bank.n == 8
    assert bank.allocation_b.shape == (6, 8)
    for i, thruster in enumerate(vehicle.thrusters):
        np.testing.assert_allclose(bank.allocation_b[:3, i], thruster.direction_b)
        np.testing.assert_allclose(
            bank.allocation_b[3:, i], np.cross(thruster.position_b, thruster.direction_b)
        )


def test_tau_sums_thruster_wrenches_and_batches() -> None:
    vehicle = falcon_vehicle()
    bank = ThrusterBank(vehicle.thrusters)
    rng = np.random.default_rng(3)
    forces = rng.uniform(-120.0, 120.0, size=(7, bank.n))
    expected = np.array(
        [
            sum(
                np.concatenate([t.direction_b * f, np.cross(t.position_b, t.direction_b * f)])
                for t, f in zip(vehicle.thrusters, row, strict=True)
            )
            for row in forces
        ]
    )
    np.testing.assert_allclose(bank.tau(forces), expected, atol=1e-12)
    np.testing.assert_allclose(bank.tau(forces[2]), expected[2], atol=1e-12)


def test_falcon_thruster_combinations_separate_surge_sway_and_yaw() -> None:
    bank = ThrusterBank(falcon_vehicle().thrusters)
    surge = bank.tau(np.array([1.0, 1.0, 1.0, 1.0, 0.0]))
    sway = bank.tau(np.array([1.0, -1.0, -1.0, 1.0, 0.0]))
    yaw = bank.tau(np.array([1.0, -1.0, 1.0, -1.0, 0.0]))
    heave = bank.tau(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
    s = 1.0 / np.sqrt(2.0)
    # The horizontal thrusters sit 5 cm below the origin: surge pitches, sway rolls.
    np.testing.assert_allclose(surge, [4 * s, 0, 0, 0, 4 * 0.05 * s, 0], atol=1e-12)
    np.testing.assert_allclose(sway, [0, 4 * s, 0, -4 * 0.05 * s, 0, 0], atol=1e-12)
    np.testing.assert_allclose(yaw, [0, 0, 0, 0, 0, 4 * (0.35 + 0.25) * s], atol=1e-12)
    np.testing.assert_allclose(heave, [0, 0, 1, 0, 0, 0], atol=1e-12)


def _lagged_bank(time_constants: tuple[float, ...]) -> ThrusterBank:
    template = falcon_vehicle().thrusters[0]
    return ThrusterBank(
        [
            dataclasses.replace(template, name=f"t{i}", time_constant=tc)
            for i, tc in enumerate(time_constants)
        ]
    )


def test_lag_step_without_time_constant_reaches_target() -> None:
    bank = _lagged_bank((0.0, 0.0))
    np.testing.assert_array_equal(
        bank.lag_step(np.array([5.0, -3.0]), np.array([100.0, 40.0]), 0.01), [100.0, 40.0]
    )


def test_lag_step_is_the_exact_first_order_response() -> None:
    bank = _lagged_bank((0.12, 0.0, 0.5))
    f0 = np.array([10.0, 0.0, -20.0])
    target = np.array([100.0, 50.0, 30.0])
    t_end = 0.3
    stepped = f0
    for _ in range(30):
        stepped = bank.lag_step(stepped, target, t_end / 30)
    one_step = bank.lag_step(f0, target, t_end)
    closed_form = target + (f0 - target) * np.exp(-t_end / np.array([0.12, 1.0, 0.5]))
    closed_form[1] = target[1]
    np.testing.assert_allclose(stepped, closed_form, rtol=1e-12)
    np.testing.assert_allclose(one_step, closed_form, rtol=1e-12)


def test_lag_step_batches_over_samples() -> None:
    bank = _lagged_bank((0.12, 0.3))
    f = np.zeros((4, 2))
    target = np.arange(8.0).reshape(4, 2)
    out = bank.lag_step(f, target, 0.05)
    assert out.shape == (4, 2)
    np.testing.assert_allclose(out[3], bank.lag_step(f[3], target[3], 0.05))


def test_bank_rejects_wrong_input_width() -> None:
    bank = ThrusterBank(falcon_vehicle().thrusters)
    with pytest.raises(ValueError, match="5 values per sample"):
        bank.static_forces(np.zeros(4))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"direction_b": np.array([1.0, 1.0, 0.0])}, "not a unit vector"),
        ({"force_coefficients": ()}, "force_coefficients is empty"),
        ({"input_min": 100.0}, "input_min must be below input_max"),
        ({"saturation_input": 0.0}, "saturation_input must be positive"),
        ({"time_constant": -0.1}, "time_constant must be >= 0"),
    ],
)
def test_bank_rejects_invalid_thrusters(change: dict[str, object], message: str) -> None:
    thruster: Thruster = dataclasses.replace(falcon_vehicle().thrusters[0], **change)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=message):
        ThrusterBank([thruster])
    with pytest.raises(ConfigError, match="no thrusters"):
        ThrusterBank([])
