"""The extended Kalman filter of the paper's Algorithm 1 (eqs. 36-39).

Time update (eq. 36): ``x_t|t-1 = f(x_t-1|t-1, u_t)``, ``P_t|t-1 = F P F^T + Q``
with ``F = df/dx`` (eq. 38) and ``Q`` the discrete process noise of the model
(``Q_D = T Q``, paper section IV.B). Measurement update (eq. 37):
``K = P H^T (H P H^T + R)^-1``, ``x_t|t = x_t|t-1 + K (y - h(x_t|t-1))`` and,
by default, the Joseph form ``P_t|t = (I - K H) P (I - K H)^T + K R K^T``, which
equals eq. 37c for the optimal gain but stays symmetric positive semi-definite
in floating point; eq. 37c itself is :attr:`CovarianceForm.STANDARD`.

Quaternion normalisation (paper section IV.B: "the quaternion should also be
normalized in each time step"): after every time and measurement update
``q <- q / |q|``, and the covariance is mapped through the normalisation's
Jacobian ``J = (I - q_hat q_hat^T) / |q|``. The time update's ``F`` therefore
includes ``J`` (it is the Jacobian of the normalised step), and the quaternion
block of ``P`` stays rank 3, tangent to the unit sphere: its null direction is
``q_hat`` itself. Measurement Jacobians may carry a radial component; it meets
that null direction and has no effect.

Process models add no noise to the quaternion components directly (the
paper's eqs. 24a and 29d have none; attitude noise enters through
``omega_b``), so ``Q_D`` needs no normalisation mapping.

Innovation gating (optional): for each sensor block ``b`` of a stacked update,
``NIS_b = r_b^T S_bb^-1 r_b`` is compared with the chi-square quantile of
``dim(b)`` degrees of freedom at the configured probability; rejected blocks are
left out of the update. All blocks' NIS are reported either way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import Enum
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from smoother.ekf import kernels
from smoother.ekf.layout import StateLayout
from smoother.errors import EstimationError

FloatArray = NDArray[np.float64]


class CovarianceForm(Enum):
    """How the measurement update writes the covariance."""

    JOSEPH = "joseph"  # (I - K H) P (I - K H)^T + K R K^T
    STANDARD = "standard"  # eq. 37c: P - K H P


class ProcessModel(Protocol):
    """A discrete process model ``x_t+1 = f(x_t, u_t) + w_t`` (Euler over ``dt``)."""

    @property
    def layout(self) -> StateLayout:
        """The state layout the model works on."""
        ...

    def step(
        self, x: FloatArray, tau_b: FloatArray | None, dt: float
    ) -> tuple[FloatArray, FloatArray]:
        """``f(x, u)`` before quaternion normalisation, and ``F = df/dx`` (eq. 38)."""
        ...

    def noise(self, dt: float) -> FloatArray:
        """Discrete process noise covariance ``Q_D`` over ``dt`` seconds."""
        ...


class Prediction(NamedTuple):
    """Result of a time update: state, covariance, and the Jacobian of the whole step."""

    x: FloatArray
    P: FloatArray
    F: FloatArray


#: Longest interval one time update crosses, s (a bound on the sub-steps of any input).
MAX_TIME_UPDATE_S = 60.0


def _euler_step(
    model: ProcessModel, x: FloatArray, P: FloatArray, tau_b: FloatArray | None, dt: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One normalised model step: ``(x, F P F^T + Q, F)``, ``F`` through the normalisation."""
    x_raw, F = model.step(x, tau_b, dt)
    P_next = kernels.propagate(x_raw, F, P, model.noise(dt), model.layout.q.start)
    return x_raw, P_next, F


def time_update(
    model: ProcessModel,
    x: FloatArray,
    P: FloatArray,
    tau_b: FloatArray | None,
    dt: float,
    *,
    max_step_s: float,
) -> Prediction:
    """Eq. 36 over ``dt`` seconds with the input held, quaternion normalised.

    Intervals longer than ``max_step_s`` (data gaps) are split into equal Euler
    sub-steps; an interval over :data:`MAX_TIME_UPDATE_S` is an error (the
    estimators' shared data check, :mod:`smoother.navigable`, already rejects
    IMU pauses that long, so only a caller bypassing it reaches this bound,
    which keeps any input from looping through millions of sub-steps). ``F`` is
    the product of the sub-steps' Jacobians and ``P`` accumulates each
    sub-step's ``Q_D``. ``P`` is symmetric up to rounding (the measurement
    update symmetrises it).
    """
    if dt <= 0.0:
        raise EstimationError(f"time update over a non-positive interval ({dt} s)")
    if dt > MAX_TIME_UPDATE_S:
        raise EstimationError(
            f"time update over {dt:.1f} s, more than {MAX_TIME_UPDATE_S:g} s without any "
            "measurement: the data has a pause the filter cannot cross; split the mission there"
        )
    steps = 1 if dt <= max_step_s else int(np.ceil(dt / max_step_s - 1e-9))
    h = dt / steps
    x, P, F_total = _euler_step(model, x, P, tau_b, h)
    for _ in range(steps - 1):
        x, P, F = _euler_step(model, x, P, tau_b, h)
        F_total = F @ F_total
    return Prediction(x, P, F_total)


class MeasurementBlock(NamedTuple):
    """One sensor's rows in a (possibly stacked) measurement update."""

    y: FloatArray
    h: FloatArray
    H: FloatArray
    R: FloatArray
    gate: float | None  # chi-square threshold on NIS, or None for no gating


class UpdateResult(NamedTuple):
    """The posterior and, over the stacked rows, the innovation ``r = y - h(x_pred)``, its
    sigma ``sqrt(diag(S))``; per block (starting at row ``starts[b]``) its NIS and whether
    it was fused."""

    x: FloatArray
    P: FloatArray
    innovation: FloatArray
    sigma: FloatArray
    starts: list[int]
    nis: list[float]
    accepted: list[bool]


class _Structure(NamedTuple):
    """Row layout of a stack of blocks: starts, sizes, bounds (starts and total) and total."""

    starts: list[int]
    sizes: tuple[int, ...]
    bounds: NDArray[np.int64]
    total: int


_STRUCTURES: dict[tuple[int, ...], _Structure] = {}


def _structure(sizes: tuple[int, ...]) -> _Structure:
    found = _STRUCTURES.get(sizes)
    if found is None:
        offsets = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.intp)
        m = int(sum(sizes))
        bounds = np.r_[offsets, m].astype(np.int64)
        found = _Structure(offsets.tolist(), sizes, bounds, m)
        _STRUCTURES[sizes] = found
    return found


#: The message of an update whose innovation covariance has no Cholesky factor.
NOT_POSITIVE_DEFINITE = (
    "an innovation covariance is not positive definite (a sensor noise of zero, or a diverged "
    "filter)"
)


def stack_noise(blocks: Sequence[MeasurementBlock]) -> FloatArray:
    """The block-diagonal ``R`` of a stack of blocks."""
    structure = _structure(tuple([b.y.shape[0] for b in blocks]))
    R = np.zeros((structure.total, structure.total))
    for start, size, b in zip(structure.starts, structure.sizes, blocks, strict=True):
        R[start : start + size, start : start + size] = b.R
    return R


def measurement_update(
    x: FloatArray,
    P: FloatArray,
    blocks: Sequence[MeasurementBlock],
    layout: StateLayout,
    *,
    form: CovarianceForm,
    R_stacked: FloatArray | None = None,
) -> UpdateResult:
    """Eq. 37 for the stacked blocks (same time stamp), with per-block gating.

    ``R_stacked``: the block-diagonal ``R`` of ``blocks`` when the caller keeps it
    (it is built from the blocks otherwise). The arithmetic is
    :func:`smoother.ekf.kernels.stacked_update`.

    After the update only ``x``'s quaternion is normalised: the update moves it
    tangentially to first order (the gain has no radial component because the
    predicted covariance has none), so the normalisation leaves ``P`` as is to
    that order; the next time update projects ``P`` exactly.
    """
    if len(blocks) == 1:
        block = blocks[0]
        H, r, R = block.H, block.y - block.h, block.R
        structure = _structure((r.shape[0],))
        gates = _gate_array((block.gate,))
    else:
        structure = _structure(tuple([b.y.shape[0] for b in blocks]))
        H = np.concatenate([b.H for b in blocks])
        m = structure.total
        y_and_h = np.concatenate([b.y for b in blocks] + [b.h for b in blocks])
        r = y_and_h[:m] - y_and_h[m:]
        R = stack_noise(blocks) if R_stacked is None else R_stacked
        gates = _gate_array(tuple([b.gate for b in blocks]))
    x_post, P_post, sigma, nis, accepted, ok = kernels.stacked_update(
        x, P, H, r, R, structure.bounds, gates, form is CovarianceForm.JOSEPH, layout.q.start
    )
    if not ok:
        raise EstimationError(NOT_POSITIVE_DEFINITE)
    accepted_list: list[bool] = accepted.tolist()
    if not any(accepted_list):
        x_post, P_post = x, P
    return UpdateResult(x_post, P_post, r, sigma, structure.starts, nis.tolist(), accepted_list)


_GATE_ARRAYS: dict[tuple[float | None, ...], FloatArray] = {}


def _gate_array(gates: tuple[float | None, ...]) -> FloatArray:
    """The gates as the kernel takes them, ``inf`` for an ungated block (kept per combination:
    a filter uses a few, the chi-square thresholds of its sensors' dimensions or none)."""
    found = _GATE_ARRAYS.get(gates)
    if found is None:
        found = _GATE_ARRAYS[gates] = np.array([math.inf if g is None else g for g in gates])
    return found
