"""Fin forces in the speed factor: the profiles against the vehicle's fin model, and the
factor's Jacobians of every key with fins (central differences)."""

from __future__ import annotations

import numpy as np
import pytest

from factors.axis_parameters import Axis
from factors.fin_forcing import FinForcing
from factors.hydrodynamic_speed import CoriolisCoupling, hydrodynamic_speed_factor
from factors.keys import KeyframeKeys, model_scales_key
from factors.testing import check_factor_jacobians
from smoother.config.model import Fin
from smoother.fins import FinBank
from smoother.graph.fin_model import bank_forcing
from tests.factors.helpers import AXIS_PARAMS as PARAMS
from tests.factors.helpers import THRUST_SEGMENTS as SEGMENTS
from tests.factors.test_hydrodynamic_speed import _random_values

K0, K1 = KeyframeKeys.at(0), KeyframeKeys.at(1)
SCALES_KEY = model_scales_key(0)


def _bank(positions: np.ndarray) -> FinBank:
    axes = [(0.0, 0.0, 1.0), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    return FinBank(
        [
            Fin(f"f{i}", positions[i], np.array(a), 4.8 + i, 0.7 * i, -0.4, 0.4)
            for i, a in enumerate(axes)
        ]
    )


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_the_profiles_give_the_fin_model_for_fins_on_the_body_axis(axis: int) -> None:
    """With the fins on the x axis the turn adds nothing to their forward speed: the
    profiles times the scales are exactly the vehicle model's fin force."""
    rng = np.random.default_rng(axis)
    bank = _bank(np.array([[-0.6 - 0.01 * i, 0.0, 0.0] for i in range(4)]))
    delta = 0.3 * rng.uniform(-1.0, 1.0, size=(3, 4))
    omega = 0.2 * rng.normal(size=(3, 3))
    nu = np.array([1.3, 0.1, -0.05])
    forcing = bank_forcing(bank, axis, delta, omega)
    scales, _ = FinForcing.scales(nu)
    model = np.array([bank.tau(np.concatenate([nu, omega[k]]), delta[k])[axis] for k in range(3)])
    np.testing.assert_allclose(forcing.profiles @ scales, model, rtol=1e-12, atol=1e-12)


def test_the_scales_derivatives_match_central_differences() -> None:
    nu = np.array([-0.7, 0.3, 0.2])
    _, analytic = FinForcing.scales(nu)
    step = 1e-7
    numeric = np.column_stack(
        [
            (FinForcing.scales(nu + step * e)[0] - FinForcing.scales(nu - step * e)[0]) / (2 * step)
            for e in np.eye(3)
        ]
    )
    np.testing.assert_allclose(analytic, numeric, atol=1e-7)


@pytest.mark.parametrize("axis", list(Axis))
@pytest.mark.parametrize("with_scales_key", [False, True])
def test_speed_factor_jacobians_with_fins(axis: Axis, with_scales_key: bool) -> None:
    rng = np.random.default_rng(int(axis) + 10)
    bank = _bank(
        np.array([[-0.6, 0.0, -0.08], [-0.6, 0.0, 0.08], [-0.6, 0.08, 0.0], [-0.6, -0.08, 0.0]])
    )
    n = SEGMENTS.durations_s.size
    omega = 0.3 * rng.normal(size=(n, 3))
    factor = hydrodynamic_speed_factor(
        K0,
        K1,
        SEGMENTS,
        PARAMS,
        sigma=0.05,
        axis=axis,
        scales_key=SCALES_KEY if with_scales_key else None,
        coriolis=CoriolisCoupling(masses_b=np.array([31.0, 66.0, 66.0]), omega_b=omega),
        fins=bank_forcing(bank, int(axis), 0.3 * rng.uniform(-1, 1, size=(n, 4)), omega),
    )
    check_factor_jacobians(factor, _random_values(rng))


def test_fin_rows_must_match_the_segments() -> None:
    bank = _bank(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="FinForcing has 2 rows"):
        hydrodynamic_speed_factor(
            K0,
            K1,
            SEGMENTS,
            PARAMS,
            sigma=0.05,
            fins=bank_forcing(bank, 0, np.zeros((2, 4)), np.zeros((2, 3))),
        )
