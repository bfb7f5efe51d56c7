"""Registration of two crossing passes' seabed patches: the offset between them, and the
mean over grid phases."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from smoother.mapping.registration import DETERMINED, RegistrationOptions, register_patches

OFFSET_N = np.array([0.3, -0.2])


def _depth(north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """A seabed with relief in every direction (m, down)."""
    mound = 0.4 * np.exp(-((north - 2.0) ** 2 + (east + 1.0) ** 2) / 4.0)
    return 20.0 + 0.5 * np.sin(north / 3.0) * np.cos(east / 4.0) - mound


def _strip(rng: np.random.Generator, along_north: bool, count: int) -> np.ndarray:
    """Points of a pass crossing the origin along north or east, 6 m wide, 18 m long,
    1 cm range noise."""
    along = rng.uniform(-9.0, 9.0, count)
    across = rng.uniform(-3.0, 3.0, count)
    north, east = (along, across) if along_north else (across, along)
    depth = _depth(north, east) + rng.normal(0.0, 0.01, count)
    return np.column_stack([north, east, depth])


def _passes() -> tuple[np.ndarray, np.ndarray]:
    """Pass A northward, pass B eastward with its navigation error ``OFFSET_N`` more."""
    rng = np.random.default_rng(5)
    a = _strip(rng, True, 4000)
    b = _strip(rng, False, 4000)
    b[:, :2] += OFFSET_N
    return a, b


def test_the_offset_is_the_difference_of_the_navigation_errors() -> None:
    a, b = _passes()
    registration = register_patches(a, b, search_m=2.0)
    assert registration.status == DETERMINED
    np.testing.assert_allclose(registration.offset_n, OFFSET_N, atol=0.03)


def test_grid_phases_average_the_registrations_of_the_shifted_points() -> None:
    a, b = _passes()
    one = RegistrationOptions()
    four = replace(one, grid_phases=4)
    half = 0.5 * one.cell_m
    phases = [
        register_patches(a + shift, b + shift, search_m=2.0, options=one)
        for shift in np.array(
            [[0.0, 0.0, 0.0], [half, 0.0, 0.0], [0.0, half, 0.0], [half, half, 0.0]]
        )
    ]
    assert len({round(float(np.linalg.norm(p.offset_n)), 6) for p in phases}) > 1
    averaged = register_patches(a, b, search_m=2.0, options=four)
    np.testing.assert_allclose(
        averaged.offset_n, np.mean([p.offset_n for p in phases], axis=0), atol=1e-12
    )
    np.testing.assert_allclose(averaged.cov_n, phases[0].cov_n)
    assert averaged.status == phases[0].status
    np.testing.assert_allclose(averaged.offset_n, OFFSET_N, atol=0.03)


def test_grid_phases_must_be_one_two_or_four() -> None:
    with pytest.raises(ValueError, match="grid_phases"):
        RegistrationOptions(grid_phases=3)
