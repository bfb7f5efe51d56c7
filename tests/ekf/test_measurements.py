"""Measurement models (paper eqs. 32-35, depth): values and Jacobians, every layout."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import pytest

from smoother import sensors
from smoother.ekf.layout import StateLayout
from smoother.ekf.measurements import (
    AccelerometerModel,
    DepthModel,
    DvlModel,
    GyroscopeModel,
    MagnetometerModel,
)
from smoother.rotations import quat_wxyz_to_R
from tests.ekf.conftest import LAYOUTS, state_for
from tests.ekf.fixtures import (
    central_difference,
    depth_spec,
    dvl_spec,
    imu_spec,
    mag_spec,
)

GRAVITY = 9.81


class _Model(Protocol):
    def predict(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def _models(layout: StateLayout) -> list[_Model]:
    return [
        AccelerometerModel(layout, imu_spec(), GRAVITY),
        GyroscopeModel(layout, imu_spec()),
        MagnetometerModel(layout, mag_spec()),
        DvlModel(layout, dvl_spec()),
        DepthModel(layout, depth_spec()),
    ]


@pytest.mark.parametrize("seed", range(3))
def test_jacobians_against_central_differences(layout: StateLayout, seed: int) -> None:
    x = state_for(layout, seed)
    for model in _models(layout):
        _, H = model.predict(x)

        def h(xx: np.ndarray, m: _Model = model) -> np.ndarray:
            return m.predict(xx)[0]

        fd = central_difference(h, x)
        np.testing.assert_allclose(H, fd, atol=1e-8, err_msg=type(model).__name__)


def test_values_match_the_sensor_models(layout: StateLayout) -> None:
    """Without biases, h equals smoother.sensors' models (omega_dot = alpha_b where the
    state has it, zero otherwise)."""
    x = state_for(layout, 7)
    if layout.b_g is not None and layout.b_a is not None:
        x[layout.b_g] = 0.0
        x[layout.b_a] = 0.0
    R_nb = quat_wxyz_to_R(x[layout.q])
    v, a, w = x[layout.v], x[layout.a], x[layout.omega]
    imu = imu_spec()
    acc = AccelerometerModel(layout, imu, GRAVITY).predict(x)[0]
    omega_dot = np.zeros(3) if layout.alpha is None else x[layout.alpha]
    expected = sensors.accelerometer(R_nb, a, w, omega_dot, imu.mounting, GRAVITY)
    np.testing.assert_allclose(acc, expected, atol=1e-12)
    gyro = GyroscopeModel(layout, imu).predict(x)[0]
    np.testing.assert_allclose(gyro, sensors.gyroscope(w, imu.mounting), atol=1e-12)
    dvl = DvlModel(layout, dvl_spec()).predict(x)[0]
    np.testing.assert_allclose(dvl, sensors.dvl_velocity(v, w, dvl_spec().mounting), atol=1e-12)
    mag_model = MagnetometerModel(layout, mag_spec())
    measured = sensors.magnetometer(R_nb, mag_spec())
    np.testing.assert_allclose(
        mag_model.predict(x)[0], mag_model.prepare(measured[None, :])[0], atol=1e-12
    )
    depth = DepthModel(layout, depth_spec()).predict(x)[0]
    p_sensor = x[layout.p] + R_nb @ depth_spec().mounting.t_b_s
    np.testing.assert_allclose(depth, [p_sensor[2]], atol=1e-12)


@pytest.mark.parametrize("name", ["kinematic-extended", "hydro-extended"])
def test_biases_add_in_the_imu_frame(name: str) -> None:
    layout = LAYOUTS[name]
    assert layout.b_g is not None and layout.b_a is not None
    x = state_for(layout, 2)
    acc = AccelerometerModel(layout, imu_spec(), GRAVITY)
    gyro = GyroscopeModel(layout, imu_spec())
    x0 = x.copy()
    x0[layout.b_g] = 0.0
    x0[layout.b_a] = 0.0
    np.testing.assert_allclose(acc.predict(x)[0] - acc.predict(x0)[0], x[layout.b_a])
    np.testing.assert_allclose(gyro.predict(x)[0] - gyro.predict(x0)[0], x[layout.b_g])
