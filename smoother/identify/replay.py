"""Open-loop replay of a vehicle model against the DVL: the test of an identified model.

The model runs from the recorded thruster inputs alone
(:func:`smoother.evaluation.model_replay.replay_model`, as the paper's Figs. 4-5), from the
smoothed state at the first input. It gives the velocity through the water; the DVL
measures it over ground (``v_b = R_b_dvl v_dvl - omega_b x t_b_dvl``), so a constant
horizontal current ``c_n`` is fitted by least squares between the two,

    v_b,dvl - v_r,model = (R_bn c_n)_{x,y}

with ``R_bn`` from the smoothed attitude at the DVL stamps, and the surge and sway RMS
differences are taken after it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config, Vehicle
from smoother.errors import EstimationError
from smoother.estimate import Estimate
from smoother.evaluation.model_replay import ModelReplay, dvl_body_velocity, replay_model
from smoother.quaternions import to_rotation_matrices
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]


@dataclass(frozen=True)
class Replay:
    """One model's open-loop replay of one mission against its DVL.

    ``surge_rms``, ``sway_rms`` (m/s) after the fitted current ``c_ne`` (north, east,
    m/s); ``t_ns`` (M,) the DVL stamps inside the replay, ``u_dvl`` and ``u_model`` (M,)
    the DVL's surge and the model's (plus the current) there.
    """

    source: str
    surge_rms: float
    sway_rms: float
    c_ne: FloatArray
    t_ns: Int64Array
    u_dvl: FloatArray
    u_model: FloatArray


def replay_against_dvl(
    vehicle: Vehicle, data: SensorData, config: Config, estimate: Estimate
) -> Replay:
    """Replay ``vehicle`` over the thruster inputs of ``data`` and compare it with the DVL
    (module docstring); ``estimate`` gives the initial state and the attitude."""
    if data.thrusters is None or data.dvl is None or len(data.thrusters) < 2:
        raise EstimationError(f"{data.source}: a replay needs thruster inputs and the DVL")
    inputs = data.thrusters
    first = int(np.searchsorted(inputs.t_ns, estimate.t_ns[0]))
    last = int(np.searchsorted(inputs.t_ns, estimate.t_ns[-1], side="right"))
    if last - first < 2:
        raise EstimationError(f"{data.source}: no thruster inputs inside the smoothed span")
    window = type(inputs)(t_ns=inputs.t_ns[first:last], u=inputs.u[first:last])
    t0 = float(window.t_ns[0])
    t_est = estimate.t_ns.astype(np.float64)
    q0 = np.array([np.interp(t0, t_est, estimate.q_nb_wxyz[:, j]) for j in range(4)])
    v0 = np.array([np.interp(t0, t_est, estimate.v_b[:, j]) for j in range(3)])
    replay = replay_model(vehicle, window, q0_nb_wxyz=q0, nu0_r=np.concatenate([v0, np.zeros(3)]))
    return _compare(replay, data, config, estimate)


def _compare(replay: ModelReplay, data: SensorData, config: Config, estimate: Estimate) -> Replay:
    assert data.dvl is not None
    dvl = dvl_body_velocity(data.dvl, data.imu, config)
    inside = (dvl.t_ns >= replay.t_ns[0]) & (dvl.t_ns <= replay.t_ns[-1])
    if np.count_nonzero(inside) < 3:
        raise EstimationError(f"{data.source}: fewer than three DVL reports inside the replay")
    t = dvl.t_ns[inside]
    tf = t.astype(np.float64)
    model = np.column_stack(
        [np.interp(tf, replay.t_ns.astype(np.float64), replay.nu_r[:, j]) for j in range(2)]
    )
    q = np.column_stack(
        [
            np.interp(tf, estimate.t_ns.astype(np.float64), estimate.q_nb_wxyz[:, j])
            for j in range(4)
        ]
    )
    R_bn = np.transpose(to_rotation_matrices(q), (0, 2, 1))[:, :2, :2]  # horizontal block
    measured = dvl.v_b[inside, :2]
    design = R_bn.reshape(-1, 2)
    c_ne, *_ = np.linalg.lstsq(design, (measured - model).ravel(), rcond=None)
    fitted = model + np.einsum("nij,j->ni", R_bn, c_ne)
    error = measured - fitted
    return Replay(
        source=data.source,
        surge_rms=float(np.sqrt(np.mean(error[:, 0] ** 2))),
        sway_rms=float(np.sqrt(np.mean(error[:, 1] ** 2))),
        c_ne=c_ne,
        t_ns=t,
        u_dvl=measured[:, 0],
        u_model=fitted[:, 0],
    )
