"""Running an EKF over a mission: the multi-rate synchronisation of paper section VI.B.

The events of :meth:`smoother.streams.SensorData.events` (time ordered; at equal
stamps thruster inputs first) are grouped into *epochs* of equal stamp. At each
epoch ``t_k+1``:

1. time update (eq. 36) over ``T = t_k+1 - t_k`` with the input held since the
   previous thruster event (the hydrodynamic EKF; the kinematic one has none);
2. a thruster event then replaces the held input;
3. the sensor events of the epoch form one stacked measurement update (eq. 37).
   The Xsens delivers accelerometer, gyro and magnetometer with one stamp, so an
   IMU epoch is a single 9-row update: for a block-diagonal ``R`` this equals
   three sequential updates, at a third of the cost.

A DVL report is fused only when it is valid (``DvlSamples.valid``), the DVL is
switched on and the report lies outside the configured outages; otherwise it
is logged (``INVALID``, or ``MONITORED``: innovation and NIS against the
prediction, not fused). The same holds for the magnetometer when switched off
or when another heading source is chosen. The extended mode also fuses an AHRS
when it is the heading source (:mod:`smoother.ekf.ahrs`, angles wrapped to the
smallest innovation).

Outputs are the filtered state at the epochs chosen by
:func:`smoother.estimate.decimation_mask` on the epoch stamps. For the RTS
smoother (:mod:`smoother.ekf.rts`) the run keeps checkpoints every
``checkpoint_interval`` epochs and can re-run any segment between two of them
bit for bit, keeping the per-epoch predictions, Jacobians and posteriors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from smoother.config.model import Config
from smoother.ekf import kernels
from smoother.ekf.ahrs import AhrsModel
from smoother.ekf.core import (
    NOT_POSITIVE_DEFINITE,
    MeasurementBlock,
    ProcessModel,
    measurement_update,
    stack_noise,
    time_update,
)
from smoother.ekf.initial import FilterState
from smoother.ekf.layout import StateLayout
from smoother.ekf.measurements import (
    AccelerometerModel,
    DepthModel,
    DvlModel,
    GyroscopeModel,
    MagnetometerModel,
)
from smoother.ekf.settings import EkfSettings
from smoother.ekf.tuning import MeasurementNoise
from smoother.errors import EstimationError
from smoother.estimate import InnovationLog, InnovationStatus, decimation_mask
from smoother.heading_source import AHRS, MAGNETOMETER, NONE, HeadingChoice, choose_heading
from smoother.streams import EventKind, SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

_THRUSTERS, _IMU, _MAG, _DEPTH, _DVL, _AHRS = (
    int(EventKind.THRUSTERS),
    int(EventKind.IMU),
    int(EventKind.MAG),
    int(EventKind.DEPTH),
    int(EventKind.DVL),
    int(EventKind.AHRS),
)


class EpochPlan(NamedTuple):
    """Events grouped by stamp: epoch ``e`` holds events ``starts[e]:starts[e + 1]``."""

    t_ns: list[int]
    starts: list[int]
    kinds: list[int]
    rows: list[int]
    is_output: list[bool]


def plan_epochs(
    data: SensorData, kinds: set[EventKind], t0_ns: int, output_rate_hz: float | None
) -> EpochPlan:
    """The epochs from ``t0_ns`` on, for the event kinds the filter uses."""
    events = data.events()
    keep = np.isin(events.kind, [int(k) for k in kinds]) & (events.t_ns >= t0_ns)
    t = events.t_ns[keep]
    if t.shape[0] == 0:
        raise EstimationError(f"{data.source}: no data after the start time")
    new_epoch = np.ones(t.shape[0], dtype=bool)
    new_epoch[1:] = t[1:] != t[:-1]
    starts = np.flatnonzero(new_epoch)
    epoch_t = t[starts]
    if output_rate_hz is None:
        is_output = np.ones(epoch_t.shape[0], dtype=bool)
    else:
        is_output = decimation_mask(epoch_t, output_rate_hz)
    return EpochPlan(
        t_ns=epoch_t.tolist(),
        starts=np.r_[starts, t.shape[0]].tolist(),
        kinds=events.kind[keep].astype(int).tolist(),
        rows=events.index[keep].tolist(),
        is_output=is_output.tolist(),
    )


@dataclass
class _SensorLog:
    """Preallocated innovation log of one sensor over the rows the plan visits.

    Row ``i`` of ``values`` is ``[innovation (dim), sigma (dim), nis]``, written at once.
    """

    sensor: str
    t_ns: Int64Array
    offset: int
    values: FloatArray
    status: NDArray[np.int8]
    nis_dof: int
    dim: int

    @classmethod
    def create(
        cls, sensor: str, t_ns: Int64Array, first_row: int, dim: int, nis_dof: int
    ) -> _SensorLog:
        m = t_ns.shape[0] - first_row
        return cls(
            sensor=sensor,
            t_ns=t_ns[first_row:].copy(),
            offset=first_row,
            values=np.full((m, 2 * dim + 1), np.nan),
            status=np.full(m, int(InnovationStatus.INVALID), dtype=np.int8),
            nis_dof=nis_dof,
            dim=dim,
        )

    def frozen(self) -> InnovationLog:
        return InnovationLog(
            sensor=self.sensor,
            t_ns=self.t_ns,
            innovation=self.values[:, : self.dim],
            sigma=self.values[:, self.dim : 2 * self.dim],
            nis=self.values[:, 2 * self.dim],
            status=self.status,
            nis_dof=self.nis_dof,
        )


@dataclass
class Outputs:
    """Estimate rows at the output epochs, filled in place (fields as in ``Estimate``)."""

    t_ns: Int64Array
    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    v_b: FloatArray
    cov_p_n: FloatArray
    cov_v_n: FloatArray
    cov_theta_b: FloatArray

    @classmethod
    def create(cls, t_ns: Int64Array) -> Outputs:
        n = t_ns.shape[0]
        return cls(
            t_ns=t_ns,
            p_n=np.zeros((n, 3)),
            q_nb_wxyz=np.zeros((n, 4)),
            v_n=np.zeros((n, 3)),
            v_b=np.zeros((n, 3)),
            cov_p_n=np.zeros((n, 3, 3)),
            cov_v_n=np.zeros((n, 3, 3)),
            cov_theta_b=np.zeros((n, 3, 3)),
        )


def write_output_row(
    out: Outputs, row: int, layout: StateLayout, x: FloatArray, P: FloatArray
) -> None:
    """Fill output ``row`` from a state and covariance: NED velocity and body attitude error
    (:func:`smoother.ekf.kernels.output_moments`)."""
    v_n, cov_v_n, cov_theta_b = kernels.output_moments(x, P, layout.v.start, layout.q.start)
    out.p_n[row] = x[layout.p]
    out.q_nb_wxyz[row] = x[layout.q]
    out.v_b[row] = x[layout.v]
    out.v_n[row] = v_n
    out.cov_p_n[row] = P[layout.p, layout.p]
    out.cov_v_n[row] = cov_v_n
    out.cov_theta_b[row] = cov_theta_b


@dataclass
class SegmentTrace:
    """Per-epoch filter quantities of one segment, for the RTS smoother.

    Row ``i`` is epoch ``start + i``: the prediction into it (``x_pred``,
    ``P_pred``, ``F`` of the time update from the previous epoch; the identity
    at the first epoch of the run) and the posterior (``x_post``, ``P_post``).
    """

    start: int
    x_pred: FloatArray
    P_pred: FloatArray
    F: FloatArray
    x_post: FloatArray
    P_post: FloatArray

    @classmethod
    def create(cls, start: int, length: int, n: int) -> SegmentTrace:
        return cls(
            start=start,
            x_pred=np.zeros((length, n)),
            P_pred=np.zeros((length, n, n)),
            F=np.zeros((length, n, n)),
            x_post=np.zeros((length, n)),
            P_post=np.zeros((length, n, n)),
        )


@dataclass
class ForwardRun:
    """Everything a forward pass produced."""

    outputs: Outputs
    innovations: dict[str, InnovationLog]
    checkpoints: list[tuple[int, FilterState]] = field(default_factory=list)
    final: FilterState | None = None
    epochs: int = 0


class _Model(Protocol):
    """A measurement model of :mod:`smoother.ekf.measurements`: the sensor it names, the
    measurement's dimension, the degrees of freedom of its NIS (the chi-square gate's),
    and ``h(x)``, ``H``."""

    sensor: str
    dim: int
    nis_dof: int

    def predict(self, x: FloatArray) -> tuple[FloatArray, FloatArray]: ...


@dataclass(frozen=True, eq=False)
class _Channel:
    """One sensor's model and data: the rows' stamps ``t_ns`` and measurements ``y``, the
    noise ``R`` (one ``(dim, dim)``, or one per row when ``R_per_row``), the chi-square
    ``gate`` (``None``: none), which rows are valid (``None``: all) and which are fused
    (``None``: all valid ones). Compared and hashed by identity (a key of :class:`_Stack`)."""

    sensor: str
    model: _Model
    t_ns: Int64Array
    y: FloatArray
    R: FloatArray
    R_per_row: bool
    gate: float | None
    valid: list[bool] | None
    fused: list[bool] | None
    wraps: bool = False

    @classmethod
    def of(
        cls,
        model: _Model,
        t_ns: Int64Array,
        y: FloatArray,
        R: FloatArray,
        gate_probability: float | None,
        *,
        valid: list[bool] | None = None,
        fused: list[bool] | None = None,
    ) -> _Channel:
        """The channel of ``model``'s sensor, gated at ``gate_probability`` on the model's
        NIS degrees of freedom (``None``: ungated)."""
        gate = (
            None if gate_probability is None else float(chi2.ppf(gate_probability, model.nis_dof))
        )
        wraps = isinstance(model, AhrsModel)
        return cls(model.sensor, model, t_ns, y, R, R.ndim == 3, gate, valid, fused, wraps)


class _Stack:
    """What a combination of channels fused at one stamp shares across epochs.

    ``R``: the stacked noise (``None`` when a channel's noise varies per row). With
    ``logs``, each epoch's innovation log is one row of a preallocated buffer,
    ``[innovation (m), sigma (m), nis (b), fused (b), log row (b)]`` for ``b`` blocks
    of ``m`` rows in all, written into the sensors' logs a chunk of epochs at a time.
    """

    def __init__(
        self,
        channels: tuple[_Channel, ...],
        blocks: list[MeasurementBlock],
        logs: dict[str, _SensorLog] | None,
    ) -> None:
        self.R = None if any(c.R_per_row for c in channels) else stack_noise(blocks)
        sizes = [b.y.shape[0] for b in blocks]
        m, n_blocks = sum(sizes), len(sizes)
        self._columns: list[NDArray[np.intp]] = []  # each block's [innovation, sigma, nis]
        start = 0
        for k, size in enumerate(sizes):
            rows = list(range(start, start + size))
            self._columns.append(np.asarray(rows + [m + i for i in rows] + [2 * m + k]))
            start += size
        self._fused_column = 2 * m + n_blocks
        self._row_column = 2 * m + 2 * n_blocks
        self._logs = None if logs is None else [logs[c.sensor] for c in channels]
        self._buffer = np.empty((_LOG_CHUNK if logs is not None else 0, 2 * m + 3 * n_blocks))
        self._count = 0

    def record(self, innovation: FloatArray, sigma: FloatArray, tail: list[float]) -> None:
        """Log one epoch: the stacked innovation and sigma, then ``nis + fused + log rows``."""
        self._buffer[self._count] = np.concatenate((innovation, sigma, tail))
        self._count += 1
        if self._count == self._buffer.shape[0]:
            self.flush()

    def flush(self) -> None:
        """Write the buffered epochs into the sensors' logs."""
        if self._logs is None or self._count == 0:
            return
        epochs = self._buffer[: self._count]
        for k, log in enumerate(self._logs):
            i = epochs[:, self._row_column + k].astype(np.intp) - log.offset
            log.values[i] = epochs[:, self._columns[k]]
            log.status[i] = np.where(epochs[:, self._fused_column + k] > 0.0, _FUSED, _GATED)
        self._count = 0


#: Epochs an innovation log buffer of :class:`_Stack` holds before it is written out.
_LOG_CHUNK = 4096


class EkfRunner:
    """One EKF (process model + measurement models) over one mission's data."""

    def __init__(
        self,
        process: ProcessModel,
        data: SensorData,
        config: Config,
        noise: MeasurementNoise,
        settings: EkfSettings,
        *,
        t0_ns: int,
        tau_b: FloatArray | None = None,
    ) -> None:
        self.process = process
        self.layout = process.layout
        self.settings = settings
        self.data = data
        self.t0_ns = t0_ns
        self._tau_b = tau_b
        lay = self.layout
        sensors = config.sensors
        p = settings.gate_probability
        imu = sensors.imu
        self._channels: dict[int, tuple[_Channel, ...]] = {
            _IMU: (
                _Channel.of(
                    AccelerometerModel(lay, imu, config.vehicle.gravity),
                    data.imu.t_ns,
                    data.imu.f_imu,
                    noise.accelerometer,
                    p,
                ),
                _Channel.of(
                    GyroscopeModel(lay, imu), data.imu.t_ns, data.imu.omega_imu, noise.gyroscope, p
                ),
            )
        }
        heading = choose_heading(data, config, use_mag=settings.use_mag)
        if data.mag is not None and sensors.mag is not None and noise.magnetometer is not None:
            mag = MagnetometerModel(lay, sensors.mag)
            fused = None if heading.mag is not None else [False] * len(data.mag)
            self._channels[_MAG] = (
                _Channel.of(
                    mag,
                    data.mag.t_ns,
                    mag.prepare(data.mag.m_mag),
                    noise.magnetometer,
                    p,
                    fused=fused,
                ),
            )
        if data.dvl is not None and sensors.dvl is not None and noise.dvl is not None:
            dvl = data.dvl
            has_cov = np.all(np.isfinite(dvl.cov_dvl), axis=(1, 2))
            R_dvl = np.where(has_cov[:, None, None], np.nan_to_num(dvl.cov_dvl), noise.dvl)
            in_outage = dvl.in_outages(t0_ns, settings.dvl_outages_s)
            self._channels[_DVL] = (
                _Channel.of(
                    DvlModel(lay, sensors.dvl),
                    dvl.t_ns,
                    dvl.v_dvl,
                    R_dvl,
                    p,
                    valid=dvl.valid.tolist(),
                    fused=(dvl.valid & ~in_outage & settings.dvl_fused).tolist(),
                ),
            )
        if data.depth is not None and sensors.depth is not None and noise.depth is not None:
            self._channels[_DEPTH] = (
                _Channel.of(
                    DepthModel(lay, sensors.depth),
                    data.depth.t_ns,
                    data.depth.depth[:, None].astype(float),
                    noise.depth,
                    p,
                ),
            )
        self.heading_source = _filter_heading(heading, extended=settings.extended)
        if (
            self.heading_source == AHRS
            and heading.ahrs is not None
            and heading.ahrs_spec is not None
        ):
            ahrs = AhrsModel(lay, heading.ahrs_spec, heading_only=heading.ahrs.heading_only)
            y_ahrs, R_ahrs = ahrs.prepare(heading.ahrs)
            self._channels[_AHRS] = (_Channel.of(ahrs, heading.ahrs.t_ns, y_ahrs, R_ahrs, p),)
        kinds = {EventKind(k) for k in self._channels}
        if tau_b is not None:
            kinds.add(EventKind.THRUSTERS)
        self.plan = plan_epochs(data, kinds, t0_ns, settings.output_rate_hz)

    @property
    def sensors(self) -> tuple[str, ...]:
        """The sensors this runner evaluates (and logs)."""
        return tuple(c.sensor for channels in self._channels.values() for c in channels)

    def _create_logs(self) -> dict[str, _SensorLog]:
        return {
            c.sensor: _SensorLog.create(
                c.sensor,
                c.t_ns,
                int(np.searchsorted(c.t_ns, self.t0_ns)),
                c.model.dim,
                c.model.nis_dof,
            )
            for channels in self._channels.values()
            for c in channels
        }

    # --- running ----------------------------------------------------------------------------

    def forward(self, initial: FilterState) -> ForwardRun:
        """The whole mission from ``initial`` (at the first epoch's stamp)."""
        plan = self.plan
        out_t = np.asarray(plan.t_ns, dtype=np.int64)[np.asarray(plan.is_output, dtype=bool)]
        outputs = Outputs.create(out_t)
        logs = self._create_logs()
        checkpoints: list[tuple[int, FilterState]] = []
        final = self._run(
            initial,
            0,
            len(plan.t_ns),
            outputs=outputs,
            logs=logs,
            trace=None,
            checkpoints=checkpoints,
        )
        return ForwardRun(
            outputs=outputs,
            innovations={name: log.frozen() for name, log in logs.items()},
            checkpoints=checkpoints,
            final=final,
            epochs=len(plan.t_ns),
        )

    def rerun(self, state: FilterState, start: int, stop: int) -> SegmentTrace:
        """Re-run epochs ``start:stop`` from the checkpoint ``state`` (taken before ``start``)."""
        trace = SegmentTrace.create(start, stop - start, self.layout.n)
        self._run(state, start, stop, outputs=None, logs=None, trace=trace, checkpoints=None)
        return trace

    def _run(
        self,
        state: FilterState,
        start: int,
        stop: int,
        *,
        outputs: Outputs | None,
        logs: dict[str, _SensorLog] | None,
        trace: SegmentTrace | None,
        checkpoints: list[tuple[int, FilterState]] | None,
    ) -> FilterState:
        lay = self.layout
        process = self.process
        channels = self._channels
        taus = self._tau_b
        settings = self.settings
        max_step = settings.max_step_s
        form = settings.covariance_form
        interval = settings.kept_checkpoint_interval
        recovery_ns = round(settings.gate_recovery_s * 1e9)
        last_fused = dict(state.last_fused_ns)
        t_list, starts, kinds, rows, is_output = self.plan
        output_row = sum(is_output[:start])
        eye = np.eye(lay.n)
        stacks: dict[tuple[_Channel, ...], _Stack] = {}
        x, P, tau_b, t_prev = state.x, state.P, state.tau_b, state.t_ns
        for e in range(start, stop):
            if checkpoints is not None and interval is not None and (e - start) % interval == 0:
                checkpoints.append(
                    (e, FilterState(t_prev, x.copy(), P.copy(), tau_b, tuple(last_fused.items())))
                )
            t = t_list[e]
            if t > t_prev:
                x, P, F = time_update(
                    process, x, P, tau_b, (t - t_prev) * 1e-9, max_step_s=max_step
                )
            else:
                F = eye
            if trace is not None:
                i = e - trace.start
                trace.x_pred[i] = x
                trace.P_pred[i] = P
                trace.F[i] = F
            blocks: list[MeasurementBlock] = []
            log_rows: list[float] = []  # integers, logged with the floats
            fused_channels: list[_Channel] = []
            for j in range(starts[e], starts[e + 1]):
                kind = kinds[j]
                row = rows[j]
                if kind == _THRUSTERS:
                    if taus is not None:  # the new input holds from this epoch on
                        tau_b = taus[row]
                    continue
                for channel in channels[kind]:
                    if channel.valid is not None and not channel.valid[row]:
                        continue  # the log row stays INVALID
                    h, H = channel.model.predict(x)
                    if channel.wraps:
                        h = AhrsModel.near(channel.y[row], h)
                    gate = channel.gate
                    if gate is not None and t - last_fused.get(channel.sensor, t) > recovery_ns:
                        gate = None  # locked out for too long: fuse this one ungated
                    block = MeasurementBlock(
                        channel.y[row],
                        h,
                        H,
                        channel.R[row] if channel.R_per_row else channel.R,
                        gate,
                    )
                    if channel.fused is None or channel.fused[row]:
                        blocks.append(block)
                        log_rows.append(row)
                        fused_channels.append(channel)
                    elif logs is not None:
                        _monitor(logs[channel.sensor], row, block, x, P, q=lay.q.start)
            if blocks:
                key = tuple(fused_channels)
                stack = stacks.get(key)
                if stack is None:
                    stack = stacks[key] = _Stack(key, blocks, logs)
                result = measurement_update(x, P, blocks, lay, form=form, R_stacked=stack.R)
                for k, channel in enumerate(fused_channels):
                    if result.accepted[k] or channel.sensor not in last_fused:
                        last_fused[channel.sensor] = t
                if logs is not None:
                    stack.record(
                        result.innovation, result.sigma, result.nis + result.accepted + log_rows
                    )
                x, P = result.x, result.P
            if trace is not None:
                i = e - trace.start
                trace.x_post[i] = x
                trace.P_post[i] = P
            if outputs is not None and is_output[e]:
                write_output_row(outputs, output_row, lay, x, P)
                output_row += 1
            t_prev = t
        for stack in stacks.values():
            stack.flush()
        return FilterState(t_prev, x, P, tau_b, tuple(last_fused.items()))


def _filter_heading(heading: HeadingChoice, *, extended: bool) -> str:
    """The heading the filter fuses: the magnetometer when chosen (the EKFs have no heading
    bias state, so an AHRS beside it is left out), an AHRS in extended mode, else none (the
    paper mode has the paper's sensors only)."""
    if heading.mag is not None:
        return MAGNETOMETER
    return AHRS if extended and heading.ahrs is not None else NONE


_FUSED = int(InnovationStatus.FUSED)
_GATED = int(InnovationStatus.GATED)


def _monitor(
    log: _SensorLog,
    row: int,
    block: MeasurementBlock,
    x_pred: FloatArray,
    P_pred: FloatArray,
    *,
    q: int,
) -> None:
    """Log a measurement that is evaluated against the prediction but not fused: the update
    kernel with a gate nothing passes gives its innovation's sigma and NIS (and leaves the
    state as it is)."""
    r = block.y - block.h
    _, _, sigma, nis, _, ok = kernels.stacked_update(
        x_pred, P_pred, block.H, r, block.R, _ONE_BLOCK[r.shape[0]], _GATE_NOTHING, True, q
    )
    if not ok:
        raise EstimationError(NOT_POSITIVE_DEFINITE)
    i = row - log.offset
    log.values[i] = np.concatenate((r, sigma, nis))
    log.status[i] = int(InnovationStatus.MONITORED)


#: Row bounds of a single block of 1-3 rows, and a gate that rejects it.
_ONE_BLOCK = {m: np.array([0, m], dtype=np.int64) for m in (1, 2, 3)}
_GATE_NOTHING = np.array([-np.inf])
