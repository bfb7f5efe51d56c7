"""The hydrodynamic model run open loop from the thruster inputs, and what it is compared with.

The paper's Figs. 4 and 5 compare the surge speed and yaw rate that the
hydrodynamic model (eq. 8) predicts from the recorded thruster inputs alone
against the DVL and the gyroscope. :func:`replay_model` integrates

    nu_r_dot = M^-1 (tau(u) - C(nu_r) nu_r - D(nu_r) nu_r - g(q)),   q_dot = 1/2 S(omega) q

with classical RK4 (steps of at most ``step_s``), each thruster input held
until the next one (zero-order hold, as the paper's section VI.B); thruster
forces follow the configured first-order lag when the vehicle has one (the
Falcon's navigation model has none). The model gives the velocity through the
water; the DVL measures it over ground, so the difference is the water
current plus model error.

The measurements are brought into the body frame with the configured
mountings: the DVL's ``v_dvl = R_dvl_b (v_b + omega_b x t_b_dvl)`` (eq. 35)
gives ``v_b = R_b_dvl v_dvl - omega_b x t_b_dvl`` with ``omega_b`` from the
gyro sample nearest in time, and the gyro's ``omega_imu = R_imu_b omega_b``
(eq. 33) gives ``omega_b = R_b_imu omega_imu``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config, Vehicle
from smoother.fins import FinBank
from smoother.streams import DvlSamples, FinAngles, ImuSamples, ThrusterInputs
from smoother.vehicle import HydrodynamicModel

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

DEFAULT_STEP_S = 0.05


@dataclass(frozen=True)
class ModelReplay:
    """Open-loop model states at ``t_ns`` (N,): ``nu_r`` (N, 6) relative velocity
    ``[u, v, w, p, q, r]`` (m/s, rad/s, body FRD) and ``q_nb_wxyz`` (N, 4)."""

    t_ns: Int64Array
    nu_r: FloatArray
    q_nb_wxyz: FloatArray


def replay_model(
    vehicle: Vehicle,
    inputs: ThrusterInputs,
    *,
    q0_nb_wxyz: FloatArray | None = None,
    nu0_r: FloatArray | None = None,
    step_s: float = DEFAULT_STEP_S,
    fins: FinAngles | None = None,
) -> ModelReplay:
    """Integrate the model over the span of ``inputs`` from ``(q0, nu0)`` (default: level, rest).

    States are returned at every input stamp. ``step_s`` bounds the RK4 step. ``fins``:
    a fin-steered vehicle's deflections, held from the inputs' stamps (their forces,
    :mod:`smoother.fins`, evaluated at every RK4 stage).
    """
    if len(inputs) < 2:
        raise ValueError("replay_model needs at least two thruster input samples")
    model = HydrodynamicModel(vehicle)
    bank = model.thrusters
    q = np.array([1.0, 0.0, 0.0, 0.0]) if q0_nb_wxyz is None else np.asarray(q0_nb_wxyz, float)
    q = q / np.linalg.norm(q)
    nu = np.zeros(6) if nu0_r is None else np.asarray(nu0_r, dtype=float).copy()
    targets = bank.static_forces(inputs.u)
    forces = targets[0].copy()
    n = len(inputs)
    nu_out = np.empty((n, 6))
    q_out = np.empty((n, 4))
    nu_out[0], q_out[0] = nu, q

    lagged = bool(np.any(bank.time_constants > 0.0))
    fin_bank = FinBank(vehicle.fins)
    deflections = None
    if fins is not None and fin_bank.n:
        held = np.searchsorted(fins.t_ns, inputs.t_ns, side="right") - 1
        deflections = np.where((held >= 0)[:, None], fins.angle[np.maximum(held, 0)], 0.0)
    delta = np.zeros(fin_bank.n)

    def rates(
        nu_r: FloatArray, q_wxyz: FloatArray, tau: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        if deflections is not None:
            tau = tau + fin_bank.tau(nu_r, delta)
        return model.nu_dot(nu_r, q_wxyz, tau), _quat_rate(q_wxyz, nu_r[3:])

    dt_all = np.diff(inputs.t_ns).astype(np.float64) * 1e-9
    for k in range(n - 1):
        substeps = max(1, math.ceil(dt_all[k] / step_s))
        h = dt_all[k] / substeps
        if deflections is not None:
            delta = deflections[k]
        for _ in range(substeps):
            forces = bank.lag_step(forces, targets[k], h) if lagged else targets[k]
            tau = model.thrust_tau(forces, nu)
            k1n, k1q = rates(nu, q, tau)
            k2n, k2q = rates(nu + 0.5 * h * k1n, q + 0.5 * h * k1q, tau)
            k3n, k3q = rates(nu + 0.5 * h * k2n, q + 0.5 * h * k2q, tau)
            k4n, k4q = rates(nu + h * k3n, q + h * k3q, tau)
            nu = nu + (h / 6.0) * (k1n + 2.0 * k2n + 2.0 * k3n + k4n)
            q = q + (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
            q = q / np.linalg.norm(q)
        nu_out[k + 1], q_out[k + 1] = nu, q
    return ModelReplay(t_ns=inputs.t_ns.copy(), nu_r=nu_out, q_nb_wxyz=q_out)


def gyro_rates_b(imu: ImuSamples, config: Config) -> FloatArray:
    """Body angular rates ``omega_b = R_b_imu omega_imu`` (N, 3), rad/s."""
    result: FloatArray = np.asarray(imu.omega_imu) @ config.sensors.imu.mounting.R_b_s.T
    return result


@dataclass(frozen=True)
class DvlBodyVelocity:
    """Valid DVL reports as body velocity over ground: ``t_ns`` (M,), ``v_b`` (M, 3) m/s FRD."""

    t_ns: Int64Array
    v_b: FloatArray


def dvl_body_velocity(dvl: DvlSamples, imu: ImuSamples, config: Config) -> DvlBodyVelocity:
    """``v_b = R_b_dvl v_dvl - omega_b x t_b_dvl`` for the valid reports (eq. 35 inverted)."""
    spec = config.sensors.dvl
    if spec is None:
        raise ValueError("the configuration has no DVL to convert reports with")
    valid = np.asarray(dvl.valid, dtype=bool)
    t_ns = dvl.t_ns[valid]
    omega_b = gyro_rates_b(imu, config)[_nearest(imu.t_ns, t_ns)]
    v_b = np.asarray(dvl.v_dvl)[valid] @ spec.mounting.R_b_s.T - np.cross(
        omega_b, spec.mounting.t_b_s
    )
    return DvlBodyVelocity(t_ns=t_ns, v_b=v_b)


def surge_rms_difference(replay: ModelReplay, dvl_v: DvlBodyVelocity) -> float:
    """RMS (m/s) of model surge minus DVL surge, at the DVL stamps inside the replay."""
    inside = (dvl_v.t_ns >= replay.t_ns[0]) & (dvl_v.t_ns <= replay.t_ns[-1])
    if not np.any(inside):
        return math.nan
    t = dvl_v.t_ns[inside]
    u_model = np.interp(t.astype(np.float64), replay.t_ns.astype(np.float64), replay.nu_r[:, 0])
    return float(np.sqrt(np.mean((u_model - dvl_v.v_b[inside, 0]) ** 2)))


def _quat_rate(q_wxyz: FloatArray, omega_b: FloatArray) -> FloatArray:
    """``1/2 S(omega_b) q`` (eq. 27d, 28) written out (the step is called 4x per RK4 step)."""
    w, x, y, z = q_wxyz
    p, q, r = omega_b
    return 0.5 * np.array(
        [
            -p * x - q * y - r * z,
            p * w + r * y - q * z,
            q * w - r * x + p * z,
            r * w + q * x - p * y,
        ]
    )


def _nearest(t_sorted: Int64Array, t_query: Int64Array) -> NDArray[np.intp]:
    """Index of the stamp in ``t_sorted`` nearest to each query stamp."""
    right = np.clip(np.searchsorted(t_sorted, t_query), 1, t_sorted.shape[0] - 1)
    left = right - 1
    pick_left = (t_query - t_sorted[left]) <= (t_sorted[right] - t_query)
    result: NDArray[np.intp] = np.where(pick_left, left, right)
    return result
