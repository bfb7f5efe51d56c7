"""The EKFs' AHRS measurement: Jacobians against central differences for every layout,
the value against the rotation, and the wrapped innovation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoother.config.model import AhrsFactor, AhrsSpec, Mounting
from smoother.ekf.ahrs import AhrsModel
from smoother.ekf.layout import StateLayout
from smoother.rotations import R_to_rpy, quat_wxyz_to_R, rpy_to_R
from tests.ekf.conftest import state_for
from tests.ekf.fixtures import central_difference

MOUNTING = Mounting(R_b_s=rpy_to_R(0.02, -0.03, math.radians(90.0)), t_b_s=np.zeros(3))


def _spec(factor: AhrsFactor) -> AhrsSpec:
    return AhrsSpec(
        rate_hz=100.0,
        mounting=MOUNTING,
        roll_pitch_sigma=0.01,
        heading_sigma=0.02,
        factor=factor,
    )


@pytest.mark.parametrize("factor", list(AhrsFactor))
@pytest.mark.parametrize("seed", range(3))
def test_jacobians_against_central_differences(
    layout: StateLayout, factor: AhrsFactor, seed: int
) -> None:
    model = AhrsModel(layout, _spec(factor), heading_only=False)
    x = state_for(layout, seed)
    _, H = model.predict(x)
    np.testing.assert_allclose(H, central_difference(lambda xx: model.predict(xx)[0], x), atol=1e-7)


def test_the_values_are_the_euler_angles_of_the_sensor_frame(layout: StateLayout) -> None:
    x = state_for(layout, 4)
    x[layout.q] /= np.linalg.norm(x[layout.q])
    model = AhrsModel(layout, _spec(AhrsFactor.ATTITUDE), heading_only=False)
    h, _ = model.predict(x)
    np.testing.assert_allclose(
        h, R_to_rpy(quat_wxyz_to_R(x[layout.q]) @ MOUNTING.R_b_s), atol=1e-12
    )
    heading = AhrsModel(layout, _spec(AhrsFactor.ATTITUDE), heading_only=True)
    assert heading.dim == 1 and heading.predict(x)[0][0] == pytest.approx(h[2])


def test_the_innovation_is_the_smallest_angle() -> None:
    y = np.array([math.pi - 0.01])
    h = np.array([-math.pi + 0.01])
    assert float((y - AhrsModel.near(y, h))[0]) == pytest.approx(-0.02)
