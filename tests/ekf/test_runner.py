"""Section VI.B synchronisation, sensor handling and logs, on a vehicle at rest."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from smoother.ekf.estimators import build_runner, initial_state, run_ekf
from smoother.ekf.hydrodynamic import thrust_from_inputs
from smoother.ekf.measurements import (
    AccelerometerModel,
    DepthModel,
    DvlModel,
    GyroscopeModel,
    MagnetometerModel,
)
from smoother.ekf.settings import EkfSettings, FilterKind
from smoother.estimate import InnovationStatus
from smoother.streams import EventKind
from smoother.vehicle import HydrodynamicModel
from tests.ekf.fixtures import falcon_config
from tests.ekf.synthetic import START_DEPTH_M, static_mission

CONFIG = falcon_config()


def test_epochs_group_equal_stamps_in_event_order() -> None:
    data = static_mission(CONFIG, duration_s=2.0)
    runner = build_runner(data, CONFIG, EkfSettings(kind=FilterKind.HYDRODYNAMIC))
    plan = runner.plan
    assert all(b > a for a, b in zip(plan.t_ns, plan.t_ns[1:], strict=False))
    # IMU and magnetometer share stamps: one epoch holds both, IMU first
    e = plan.t_ns.index(int(data.imu.t_ns[1]))
    kinds = plan.kinds[plan.starts[e] : plan.starts[e + 1]]
    assert kinds == [int(EventKind.IMU), int(EventKind.MAG)]
    # every event from the start (the first IMU sample with an input to hold) is planned
    assert runner.t0_ns == int(data.imu.t_ns[1])
    assert len(plan.kinds) == int(np.count_nonzero(data.events().t_ns >= runner.t0_ns))
    # the kinematic EKF has no input: thruster events are not epochs of it
    kinematic = build_runner(data, CONFIG, EkfSettings(kind=FilterKind.KINEMATIC))
    assert int(EventKind.THRUSTERS) not in kinematic.plan.kinds


class _RecordingProcess:
    """Wraps a process model and records the input held over each time update."""

    def __init__(self, inner: object) -> None:
        self.inner = inner
        self.calls: list[tuple[float, float]] = []

    @property
    def layout(self):
        return self.inner.layout  # type: ignore[attr-defined]

    def step(self, x, tau_b, dt):
        self.calls.append((dt, float(tau_b[0])))
        return self.inner.step(x, tau_b, dt)  # type: ignore[attr-defined]

    def noise(self, dt):
        return self.inner.noise(dt)  # type: ignore[attr-defined]


def test_time_update_holds_the_previous_input() -> None:
    """An input event at t switches the input only after the time update to t."""
    n_thr = len(CONFIG.vehicle.thrusters)
    data = static_mission(CONFIG, duration_s=1.0)
    assert data.thrusters is not None
    u = np.zeros((len(data.thrusters), n_thr))
    u[len(u) // 2 :, :4] = 50.0  # forward thrust from the middle on
    thrusters = dataclasses.replace(data.thrusters, u=u)
    data = dataclasses.replace(data, thrusters=thrusters)
    settings = EkfSettings(kind=FilterKind.HYDRODYNAMIC, output_rate_hz=None)
    runner = build_runner(data, CONFIG, settings)
    recorder = _RecordingProcess(runner.process)
    runner.process = recorder
    runner.forward(initial_state(runner, data, CONFIG, settings))
    tau = thrust_from_inputs(HydrodynamicModel(CONFIG.vehicle), u)[:, 0]
    switch_ns = int(thrusters.t_ns[len(u) // 2])
    # every time update ending at or before the switch used the old input, later ones the new
    t_end = runner.plan.t_ns[1:]
    used = np.array([tau_used for _, tau_used in recorder.calls])
    before = np.asarray(t_end) <= switch_ns
    np.testing.assert_array_equal(used[before], tau[0])
    np.testing.assert_array_equal(used[~before], tau[-1])


def test_dvl_validity_outages_and_switch() -> None:
    valid = np.ones(1000, dtype=bool)
    valid[::4] = False
    data = static_mission(CONFIG, duration_s=10.0, dvl_valid=valid)
    kinematic = EkfSettings(kind=FilterKind.KINEMATIC, dvl_outages_s=((4.0, 6.0),))
    log = run_ekf(data, CONFIG, kinematic).innovations["dvl"]
    t_rel = (log.t_ns - data.imu.t_ns[0]) * 1e-9
    status = log.status
    assert np.all(status[~data.dvl.valid[-len(status) :]] == InnovationStatus.INVALID)  # type: ignore[union-attr]
    in_outage = (t_rel >= 4.0) & (t_rel <= 6.0) & (status != InnovationStatus.INVALID)
    assert np.all(status[in_outage] == InnovationStatus.MONITORED)
    assert np.any(status == InnovationStatus.FUSED)
    assert np.all(np.isnan(log.nis[status == InnovationStatus.INVALID]))
    # the hydrodynamic EKF leaves the DVL out by default but still evaluates it
    hydro = run_ekf(data, CONFIG, EkfSettings(kind=FilterKind.HYDRODYNAMIC))
    counts = hydro.innovations["dvl"].counts()
    assert counts["fused"] == 0 and counts["monitored"] > 0
    assert hydro.summary["dvl_fused"] is False


@pytest.mark.parametrize("kind", list(FilterKind))
@pytest.mark.parametrize("extended", [False, True])
def test_vehicle_at_rest(kind: FilterKind, extended: bool) -> None:
    """Both filters hold a vehicle at rest; magnetometer and depth innovations are white."""
    data = static_mission(CONFIG, duration_s=20.0, seed=3)
    estimate = run_ekf(data, CONFIG, EkfSettings(kind=kind, extended=extended))
    assert np.all(np.abs(estimate.p_n[:, :2]) < 5 * estimate.sigma_p_n[:, :2] + 0.01)
    np.testing.assert_allclose(estimate.p_n[:, 2], START_DEPTH_M, atol=0.01)
    assert np.all(np.linalg.norm(estimate.v_n, axis=1) < 0.05)
    np.testing.assert_allclose(np.linalg.norm(estimate.q_nb_wxyz, axis=1), 1.0, atol=1e-12)
    for sensor in ("mag", "depth"):
        log = estimate.innovations[sensor]
        mean_nis = float(np.mean(log.nis[log.accepted]))
        assert 0.6 * log.nis_dof < mean_nis < 1.4 * log.nis_dof, sensor
    assert estimate.summary["mode"] == ("extended" if extended else "paper")


def test_each_sensor_log_follows_its_measurement_model() -> None:
    """The runner names, sizes and counts the degrees of freedom of each sensor's log as
    its measurement model declares (the magnetometer's unit vector: 3 values, NIS dof 2)."""
    data = static_mission(CONFIG, duration_s=2.0)
    estimate = run_ekf(data, CONFIG, EkfSettings(kind=FilterKind.KINEMATIC))
    models = (AccelerometerModel, GyroscopeModel, MagnetometerModel, DvlModel, DepthModel)
    assert list(estimate.innovations) == [model.sensor for model in models]
    for model in models:
        log = estimate.innovations[model.sensor]
        assert log.innovation.shape[1] == log.sigma.shape[1] == model.dim, model.sensor
        assert log.nis_dof == model.nis_dof, model.sensor
    assert (estimate.innovations["mag"].nis_dof, estimate.innovations["depth"].nis_dof) == (2, 1)


def test_hydrodynamic_ekf_needs_thrusters() -> None:
    data = dataclasses.replace(static_mission(CONFIG, duration_s=2.0), thrusters=None)
    from smoother.errors import EstimationError

    with pytest.raises(EstimationError, match="thruster"):
        run_ekf(data, CONFIG, EkfSettings(kind=FilterKind.HYDRODYNAMIC))


def test_logs_do_not_depend_on_the_log_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    """Innovation logs buffered per epoch and written out in chunks of 7 epochs (several
    chunks and a partial last one) equal those written out once at the end."""
    import smoother.ekf.runner as runner_module

    data = static_mission(CONFIG, duration_s=2.0)
    settings = EkfSettings(kind=FilterKind.KINEMATIC, extended=True, gate_probability=0.9999)
    once = run_ekf(data, CONFIG, settings)
    monkeypatch.setattr(runner_module, "_LOG_CHUNK", 7)
    chunked = run_ekf(data, CONFIG, settings)
    assert set(once.innovations) == set(chunked.innovations) >= {"accelerometer", "mag", "dvl"}
    for sensor, log in once.innovations.items():
        other = chunked.innovations[sensor]
        assert np.count_nonzero(log.status == InnovationStatus.FUSED) > 10, sensor
        np.testing.assert_array_equal(log.status, other.status)
        np.testing.assert_array_equal(log.innovation, other.innovation)
        np.testing.assert_array_equal(log.sigma, other.sigma)
        np.testing.assert_array_equal(log.nis, other.nis)
