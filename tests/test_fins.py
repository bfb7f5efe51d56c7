"""Control surfaces: the fin force model (lift and drag with the speed squared and the
angle of attack), its Jacobian against central differences, and [[vehicle.fins]]."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoother.config.fins import fins_to_toml
from smoother.config.model import Fin
from smoother.errors import ConfigError
from smoother.fins import FinBank
from tests.test_config import falcon_document, parse

RUDDER = Fin("rudder", np.array([-0.6, 0.0, -0.08]), np.array([0.0, 0.0, 1.0]), 4.8, 0.5, -0.4, 0.4)
PLANE = Fin("plane", np.array([-0.6, 0.08, 0.0]), np.array([0.0, 1.0, 0.0]), 4.8, 0.5, -0.4, 0.4)


def test_a_rudder_at_the_tail_pushes_to_starboard_and_yaws_to_port() -> None:
    bank = FinBank([RUDDER])
    tau = bank.tau(np.array([1.5, 0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.1]))
    lift = 4.8 * 1.5**2 * 0.1
    assert tau[1] == pytest.approx(lift)  # +y: starboard
    assert tau[5] == pytest.approx(-0.6 * lift)  # N = x Y < 0 at the tail
    assert tau[0] == pytest.approx(-0.5 * 1.5**2 * 0.01)  # drag grows with delta^2
    backwards = bank.tau(np.array([-1.5, 0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.1]))
    assert backwards[1] == pytest.approx(-lift)  # reversed flow reverses the lift


def test_a_stern_plane_lifts_the_tail_and_pitches_the_nose_down() -> None:
    tau = FinBank([PLANE]).tau(np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]), np.array([0.1]))
    assert tau[2] < 0.0 and tau[4] < 0.0


def test_sideslip_at_the_tail_is_opposed_by_the_fin() -> None:
    """Moving to starboard with the rudder straight: the fin's lift pushes to port."""
    tau = FinBank([RUDDER]).tau(np.array([1.5, 0.2, 0.0, 0.0, 0.0, 0.0]), np.array([0.0]))
    assert tau[1] == pytest.approx(-4.8 * 1.5 * 0.2)


@pytest.mark.parametrize("seed", range(4))
def test_the_jacobian_matches_central_differences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    bank = FinBank([RUDDER, PLANE])
    nu = np.concatenate([[1.0 + rng.uniform()], 0.3 * rng.normal(size=5)])
    delta = rng.uniform(-0.3, 0.3, size=2)
    _, analytic = bank.tau_and_jacobian(nu, delta)
    step = 1e-6
    numeric = np.column_stack(
        [
            (bank.tau(nu + step * e, delta) - bank.tau(nu - step * e, delta)) / (2 * step)
            for e in np.eye(6)
        ]
    )
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-8)


def test_batched_forces_equal_single_ones() -> None:
    rng = np.random.default_rng(4)
    bank = FinBank([RUDDER, PLANE])
    nu, delta = rng.normal(size=(5, 6)), rng.uniform(-0.5, 0.5, size=(5, 2))
    batched = bank.tau(nu, delta)
    for k in range(5):
        np.testing.assert_allclose(batched[k], bank.tau(nu[k], delta[k]))


def _with_fins(*fins: dict[str, object]) -> dict[str, object]:
    document = falcon_document()
    document["vehicle"]["fins"] = list(fins)
    return document


RUDDER_TOML = {
    "name": "rudder",
    "position_b": [-0.6, 0.0, -0.08],
    "axis_b": [0.0, 0.0, 1.0],
    "area": 0.00665,
    "input_range": [-13.6, 13.6],
}


def test_fins_are_read_from_the_area_and_written_back() -> None:
    config = parse(_with_fins(RUDDER_TOML))
    (fin,) = config.vehicle.fins
    assert fin.lift_coefficient == pytest.approx(0.5 * 1000.0 * 0.00665 * 3.12)
    assert fin.angle_max == pytest.approx(math.radians(13.6))
    again = parse(_with_fins(*fins_to_toml(config.vehicle.fins)))
    assert again.vehicle.fins[0].lift_coefficient == pytest.approx(fin.lift_coefficient)
    assert again.vehicle.fins[0].angle_min == pytest.approx(fin.angle_min)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"axis_b": [1.0, 0.0, 0.0]}, "not perpendicular to the body x axis"),
        ({"axis_b": [0.0, 0.0, 2.0]}, "give a unit vector"),
        ({"lift_coefficient": 4.0}, "either lift_coefficient or area"),
        ({"input_range": [-90, 90]}, "beyond 60 deg"),
        ({"input_unit": "grad"}, "must be one of"),
    ],
)
def test_bad_fins_are_one_line_naming_the_key(change: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse(_with_fins({**RUDDER_TOML, **change}))
