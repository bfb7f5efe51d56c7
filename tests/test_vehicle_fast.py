"""The combined model evaluation of :meth:`HydrodynamicModel.nu_dot_and_jacobians`."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.vehicle import HydrodynamicModel
from tests.test_vehicle import MODELS, _numerical_jacobian, _random_state


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("name", list(MODELS))
def test_matches_nu_dot_and_central_differences_off_the_unit_sphere(name: str, seed: int) -> None:
    """The polynomial rotation: the derivative holds for a quaternion that is not normalised."""
    model: HydrodynamicModel = MODELS[name]
    nu, q, tau = _random_state(np.random.default_rng(100 + seed))
    q = 1.1 * q
    combined = model.nu_dot_and_jacobians(nu, q, tau)
    np.testing.assert_allclose(combined.nu_dot, model.nu_dot(nu, q, tau), rtol=1e-13, atol=1e-12)
    numerical_nu = _numerical_jacobian(lambda x: model.nu_dot(x, q, tau), nu)
    numerical_q = _numerical_jacobian(lambda x: model.nu_dot(nu, x, tau), q)
    np.testing.assert_allclose(combined.D_nudot_nu, numerical_nu, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(combined.D_nudot_q, numerical_q, rtol=1e-6, atol=1e-7)


def test_at_rest_and_level_with_the_speed_gain() -> None:
    """At ``|v_r| = 0`` the speed gain's term is left out: the symmetric difference sees none.

    ``|x| x`` has no second derivative at 0, so the differences' error is ``d_q h / m``:
    a step of 1e-9 keeps it below the tolerance.
    """
    model: HydrodynamicModel = MODELS[sorted(MODELS)[-1]]
    nu = np.array([0.0, 0.0, 0.0, 0.1, -0.2, 0.05])
    q = np.array([1.0, 0.0, 0.0, 0.0])
    tau = np.zeros(6)
    combined = model.nu_dot_and_jacobians(nu, q, tau)
    numerical_nu = _numerical_jacobian(lambda x: model.nu_dot(x, q, tau), nu, h=1e-9)
    np.testing.assert_allclose(combined.D_nudot_nu, numerical_nu, rtol=1e-6, atol=1e-7)
