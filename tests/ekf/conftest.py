"""Fixtures for the EKF tests."""

from __future__ import annotations

import numpy as np
import pytest

from smoother.ekf.layout import StateLayout, hydrodynamic_layout, kinematic_layout
from tests.ekf.fixtures import random_state


def layout_slices(layout: StateLayout) -> dict[str, slice]:
    """Block name -> slice for a layout."""
    out = {"p_n": layout.p, "v_b": layout.v, "a_b": layout.a, "q_nb_wxyz": layout.q}
    out["omega_b"] = layout.omega
    if layout.alpha is not None:
        out["alpha_b"] = layout.alpha
    if layout.b_g is not None and layout.b_a is not None:
        out["b_g_imu"] = layout.b_g
        out["b_a_imu"] = layout.b_a
    return out


LAYOUTS = {
    "kinematic-paper": kinematic_layout(extended=False),
    "kinematic-extended": kinematic_layout(extended=True),
    "hydro-paper": hydrodynamic_layout(extended=False),
    "hydro-extended": hydrodynamic_layout(extended=True),
}


@pytest.fixture(params=sorted(LAYOUTS))
def layout(request: pytest.FixtureRequest) -> StateLayout:
    """Every state layout of both filters in both modes."""
    return LAYOUTS[request.param]


def state_for(layout: StateLayout, seed: int) -> np.ndarray:
    """A random state for ``layout``."""
    return random_state(layout.n, layout_slices(layout), np.random.default_rng(seed))
