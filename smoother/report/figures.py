"""The report's figures, drawn with matplotlib's Agg renderer into PNG bytes.

Every figure is ``FIGURE_WIDTH_PX`` wide at ``DPI``; its height depends on its
content (one row per estimator, per sensor, ...) and is recorded with the PNG.
Times are seconds from the mission start (the first stamp of any stream);
positions are local NED metres, plotted East right and North up (paper Fig. 6).
Each estimator keeps one colour across all figures; the reference is black,
the DVL blue and the hydrodynamic model red (as in the paper's Figs. 4-5).
No pyplot state is used: each figure is its own ``matplotlib.figure.Figure``.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure as MplFigure
from numpy.typing import NDArray

from smoother.estimate import Estimate, InnovationLog, InnovationStatus
from smoother.evaluation.metrics import Evaluation
from smoother.evaluation.model_replay import DvlBodyVelocity, ModelReplay
from smoother.evaluation.reference import Reference, SurveyedPath, TimedReference
from smoother.streams import DvlSamples

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

DPI = 100
FIGURE_WIDTH_PX = 1200
_WIDTH_IN = FIGURE_WIDTH_PX / DPI
_MAX_LINE_POINTS = 20_000
_REFERENCE = "black"
_DVL = "tab:blue"
_MODEL = "tab:red"
_PALETTE = (
    "tab:green",
    "tab:orange",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
    "gold",
    "navy",
)
_LINE_STYLES = ("-", "--")  # alternate, so that overlapping trajectories stay visible
_Z_LIMIT = 6.0
_HISTOGRAM_COLUMNS = 3


@dataclass(frozen=True)
class Figure:
    """One rendered figure: ``name`` (an identifier), ``title``, ``caption``, PNG bytes."""

    name: str
    title: str
    caption: str
    png: bytes
    width_px: int
    height_px: int


def estimator_colours(names: Sequence[str]) -> dict[str, str]:
    """A fixed colour per estimator, in the given order."""
    return {name: _PALETTE[i % len(_PALETTE)] for i, name in enumerate(names)}


def top_view(
    estimates: Mapping[str, Estimate],
    evaluations: Mapping[str, Evaluation],
    reference: Reference | None,
    colours: Mapping[str, str],
) -> Figure:
    """Horizontal trajectories of all estimators with the reference (paper Fig. 6)."""
    fig = _new_figure(8.0)
    ax = fig.add_subplot()
    if isinstance(reference, TimedReference):
        ax.plot(*_east_north(reference.p_n), color=_REFERENCE, lw=2.0, label="reference")
    elif isinstance(reference, SurveyedPath):
        ax.plot(
            reference.points_n[:, 1],
            reference.points_n[:, 0],
            color=_REFERENCE,
            lw=2.0,
            ls="--",
            marker="o",
            ms=3,
            label="surveyed path",
        )
    aligned = False
    for i, (name, estimate) in enumerate(estimates.items()):
        p_n = estimate.p_n
        evaluation = evaluations.get(name)
        if evaluation is not None and not _is_identity(evaluation):
            p_n = evaluation.transform.points(p_n)
            aligned = True
        east, north = _east_north(p_n)
        ax.plot(east, north, color=colours[name], lw=1.3, ls=_LINE_STYLES[i % 2], label=name)
        ax.plot(east[-1], north[-1], marker="x", color=colours[name], ms=8, mew=2)
    first = next(iter(estimates.values()), None)
    if first is not None:
        ax.plot(first.p_n[0, 1], first.p_n[0, 0], "ko", ms=6, mfc="white", label="start")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    caption = (
        "Top view, North up, East right, local NED metres from the start; "
        "crosses mark each estimator's end point."
    )
    if aligned:
        caption += " Estimates are shown after the alignment stated in the metrics."
    return _finish(fig, "top-view", "Trajectories (top view)", caption)


def _time_series_axes(ax: Axes, ylabel: str) -> None:
    """Label a model-against-sensor axis: time in s, ``ylabel``, grid and legend."""
    ax.set_xlabel("Time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9)


def surge_model_vs_dvl(
    replay: ModelReplay, dvl_v: DvlBodyVelocity, t0_ns: int, rms_m_s: float
) -> Figure:
    """Surge speed of the open-loop hydrodynamic model against the DVL (paper Fig. 4)."""
    fig = _new_figure(4.5)
    ax = fig.add_subplot()
    ax.plot(_seconds(dvl_v.t_ns, t0_ns), dvl_v.v_b[:, 0], ".", color=_DVL, ms=2.5, label="DVL")
    ax.plot(_seconds(replay.t_ns, t0_ns), replay.nu_r[:, 0], color=_MODEL, lw=1.3, label="model")
    _time_series_axes(ax, "u [m/s]")
    caption = (
        "Surge speed predicted by the hydrodynamic model from the thruster inputs alone "
        "(open loop, through the water) against the DVL's surge over ground "
        f"(valid reports, lever arm removed). RMS difference {rms_m_s:.3f} m/s; "
        "a water current shows as an offset."
    )
    return _finish(fig, "surge-model-dvl", "Surge speed: model against DVL", caption)


def yaw_rate_model_vs_gyro(
    replay: ModelReplay, t_gyro_ns: Int64Array, r_gyro: FloatArray, t0_ns: int
) -> Figure:
    """Yaw rate of the open-loop hydrodynamic model against the gyroscope (paper Fig. 5)."""
    fig = _new_figure(4.5)
    ax = fig.add_subplot()
    keep = _thin(t_gyro_ns.shape[0])
    ax.plot(_seconds(t_gyro_ns[keep], t0_ns), r_gyro[keep], color=_DVL, lw=0.8, label="gyroscope")
    ax.plot(_seconds(replay.t_ns, t0_ns), replay.nu_r[:, 5], color=_MODEL, lw=1.3, label="model")
    _time_series_axes(ax, "r [rad/s]")
    caption = (
        "Body yaw rate predicted by the hydrodynamic model from the thruster inputs alone "
        "(open loop) against the gyroscope, rotated into the body frame."
    )
    return _finish(fig, "yaw-rate-model-gyro", "Yaw rate: model against gyroscope", caption)


def position_errors(
    estimates: Mapping[str, Estimate],
    evaluations: Mapping[str, Evaluation],
    t0_ns: int,
    colours: Mapping[str, str],
) -> Figure:
    """Position error per NED axis against time with the estimators' 3-sigma bands.

    Without a timed reference (no errors known) only the bands are drawn. The
    vertical range follows the error (see :func:`_error_axis_half_range`), so
    that a band that is far too wide, or explodes somewhere, does not flatten it.
    """
    names = list(estimates)
    fig = _new_figure(0.8 + 2.0 * len(names))
    axes = fig.subplots(len(names), 3, sharex=True, squeeze=False)
    with_errors = False
    for row, name in enumerate(names):
        estimate = estimates[name]
        evaluation = evaluations.get(name)
        series = None if evaluation is None else evaluation.errors
        if series is not None:
            t_ns, cov = series.t_ns, series.cov_p_n
            error: FloatArray | None = series.e_p_n
            with_errors = True
        else:
            t_ns, cov, error = estimate.t_ns, estimate.cov_p_n, None
        t = _seconds(t_ns, t0_ns)
        sigma = (
            np.sqrt(np.maximum(np.einsum("nii->ni", cov), 0.0))
            if cov is not None
            else np.zeros((t.shape[0], 3))
        )
        for col, axis in enumerate(("north", "east", "down")):
            ax: Axes = axes[row, col]
            ax.fill_between(
                t, -3.0 * sigma[:, col], 3.0 * sigma[:, col], color=colours[name], alpha=0.2, lw=0
            )
            if error is not None:
                ax.plot(t, error[:, col], color=colours[name], lw=1.0)
            half = _error_axis_half_range(None if error is None else error[:, col], sigma[:, col])
            ax.set_ylim(-half, half)
            ax.axhline(0.0, color="black", lw=0.5)
            ax.grid(True, alpha=0.3)
            if row == 0:
                ax.set_title(f"{axis} [m]", fontsize=10)
            if col == 0:
                ax.set_ylabel(name, fontsize=9)
            if row == len(names) - 1:
                ax.set_xlabel("Time [s]")
    if with_errors:
        title = "Position error with 3-sigma bands"
        caption = (
            "Estimate minus reference per NED axis (line) and the estimator's own "
            "+-3 sigma position uncertainty (band): a consistent estimator stays inside."
        )
    else:
        title = "Position uncertainty (3 sigma)"
        caption = "No timed reference: the estimators' +-3 sigma position bands per NED axis."
    return _finish(fig, "position-error", title, caption)


def water_current(
    estimates: Mapping[str, Estimate],
    reference: Reference | None,
    t0_ns: int,
    colours: Mapping[str, str],
) -> Figure:
    """Water current north and east components over time with 3-sigma bands and the truth."""
    fig = _new_figure(5.5)
    axes = fig.subplots(2, 1, sharex=True, squeeze=False)[:, 0]
    for i, axis in enumerate(("north", "east")):
        ax: Axes = axes[i]
        lines: list[FloatArray] = []
        bands: list[FloatArray] = []
        if isinstance(reference, TimedReference) and reference.c_n is not None:
            lines.append(reference.c_n[:, i])
            ax.plot(
                _seconds(reference.t_ns, t0_ns),
                reference.c_n[:, i],
                color=_REFERENCE,
                lw=1.5,
                label="truth",
            )
        for name, estimate in estimates.items():
            if estimate.c_n is None or estimate.cov_c_n is None:
                continue
            t = _seconds(estimate.t_ns, t0_ns)
            sigma = np.sqrt(np.maximum(estimate.cov_c_n[:, i, i], 0.0))
            c = estimate.c_n[:, i]
            lines.append(c)
            bands.append(3.0 * sigma)
            ax.fill_between(t, c - 3 * sigma, c + 3 * sigma, color=colours[name], alpha=0.2, lw=0)
            ax.plot(t, c, color=colours[name], lw=1.2, label=name)
        ax.set_ylim(*_value_axis_limits(lines, bands))
        ax.set_ylabel(f"c {axis} [m/s]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=9)
    axes[-1].set_xlabel("Time [s]")
    caption = (
        "Water current over ground (NED) estimated by the estimators that carry it, with "
        "+-3 sigma bands; the truth where the reference knows it."
    )
    return _finish(fig, "water-current", "Water current", caption)


def dvl_timeline(
    dvl: DvlSamples | None,
    estimates: Mapping[str, Estimate],
    t0_ns: int,
    t_end_ns: int,
    colours: Mapping[str, str],
) -> Figure:
    """DVL reports received (valid / flagged invalid) and the ones each estimator rejected."""
    rows: list[tuple[str, FloatArray, str]] = []
    if dvl is not None:
        valid = np.asarray(dvl.valid, dtype=bool)
        rows.append((f"valid ({int(valid.sum())})", _seconds(dvl.t_ns[valid], t0_ns), "tab:green"))
        rows.append(
            (
                f"flagged invalid ({int((~valid).sum())})",
                _seconds(dvl.t_ns[~valid], t0_ns),
                "tab:red",
            )
        )
    for name, estimate in estimates.items():
        log = estimate.innovations.get("dvl")
        if log is None:
            continue
        gated = log.status == InnovationStatus.GATED
        label = f"rejected by {name} ({int(gated.sum())})"
        rows.append((label, _seconds(log.t_ns[gated], t0_ns), colours[name]))
    fig = _new_figure(1.4 + 0.45 * max(len(rows), 1))
    ax = fig.add_subplot()
    for i, (_, times, colour) in enumerate(rows):
        if times.size:
            ax.eventplot([times], lineoffsets=i, linelengths=0.8, colors=colour, linewidths=0.6)
    ax.set_yticks(range(len(rows)), [label for label, _, _ in rows])
    ax.set_ylim(-0.7, max(len(rows), 1) - 0.3)
    ax.invert_yaxis()
    ax.set_xlim(0.0, max(_seconds(np.array([t_end_ns]), t0_ns)[0], 1e-3))
    ax.set_xlabel("Time [s]")
    ax.grid(True, axis="x", alpha=0.3)
    if dvl is None:
        caption = "The mission has no DVL reports."
    else:
        caption = (
            f"One tick per DVL report ({len(dvl)} received); blank stretches are dropouts with "
            "no report at all. Lower rows: reports each estimator rejected with its innovation "
            "gate (counts in brackets)."
        )
    return _finish(fig, "dvl-timeline", "DVL availability and rejected reports", caption)


def innovation_histograms(estimates: Mapping[str, Estimate], colours: Mapping[str, str]) -> Figure:
    """Histograms of normalised innovations ``r_i / sigma_i`` per sensor, with N(0, 1).

    Estimators whose logs of a sensor are identical (an RTS smoother keeps its
    filter's innovations) share one line, labelled with all their names.
    """
    sensors = sorted({s for e in estimates.values() for s in e.innovations})
    n_rows = max(1, math.ceil(len(sensors) / _HISTOGRAM_COLUMNS))
    fig = _new_figure(0.6 + 3.6 * n_rows)
    axes = fig.subplots(n_rows, _HISTOGRAM_COLUMNS, squeeze=False)
    bins = np.linspace(-_Z_LIMIT, _Z_LIMIT, 61).tolist()
    z_grid = np.linspace(-_Z_LIMIT, _Z_LIMIT, 241)
    for index in range(n_rows * _HISTOGRAM_COLUMNS):
        ax: Axes = axes[index // _HISTOGRAM_COLUMNS, index % _HISTOGRAM_COLUMNS]
        if index >= len(sensors):
            ax.set_axis_off()
            continue
        sensor = sensors[index]
        ax.plot(z_grid, np.exp(-0.5 * z_grid**2) / math.sqrt(2 * math.pi), "k--", lw=1.0)
        for names, log in _distinct_logs(estimates, sensor):
            z = normalised_innovations(log)
            if z.size == 0:
                continue
            ax.hist(
                np.clip(z, -_Z_LIMIT, _Z_LIMIT),
                bins=bins,
                density=True,
                histtype="step",
                color=colours[names[0]],
                lw=1.2,
                label=f"{' = '.join(names)}: NIS {_mean_nis(log):.2f} / {log.nis_dof}",
            )
        ax.set_title(sensor, fontsize=10)
        ax.set_xlabel("innovation / sigma")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", fontsize=7)
    caption = (
        "Innovations divided by their predicted sigma, all components pooled, for every "
        "evaluated measurement (clipped to +-6); dashed: the standard normal a consistent "
        "filter gives. Legend: mean NIS against its expected value (degrees of freedom)."
    )
    return _finish(fig, "innovations", "Innovation histograms", caption)


def _distinct_logs(
    estimates: Mapping[str, Estimate], sensor: str
) -> list[tuple[list[str], InnovationLog]]:
    """The estimators' logs of ``sensor``, identical logs merged (names in order)."""
    groups: list[tuple[list[str], InnovationLog]] = []
    for name, estimate in estimates.items():
        log = estimate.innovations.get(sensor)
        if log is None:
            continue
        for names, seen in groups:
            if _same_log(seen, log):
                names.append(name)
                break
        else:
            groups.append(([name], log))
    return groups


def _same_log(a: InnovationLog, b: InnovationLog) -> bool:
    return a is b or (
        a.t_ns.shape == b.t_ns.shape
        and np.array_equal(a.t_ns, b.t_ns)
        and np.array_equal(a.innovation, b.innovation, equal_nan=True)
        and np.array_equal(a.status, b.status)
    )


def _error_axis_half_range(error: FloatArray | None, sigma: FloatArray) -> float:
    """Half the vertical range of an error panel: the error's largest magnitude with a
    margin, widened to show the typical 3-sigma band (its 98th percentile) up to three
    times the error; without an error, the typical band."""
    band = _percentile_or_zero(3.0 * sigma, 98.0)
    largest = float(np.nanmax(np.abs(error))) if error is not None and error.size else 0.0
    if not math.isfinite(largest) or largest == 0.0:
        return 1.05 * band if band > 0.0 else 1.0
    return max(1.15 * largest, min(1.05 * band, 3.0 * largest))


def _value_axis_limits(
    lines: Sequence[FloatArray], bands: Sequence[FloatArray]
) -> tuple[float, float]:
    """Vertical limits that show every line, with the typical band up to twice their span."""
    values = np.concatenate([v[np.isfinite(v)] for v in lines]) if lines else np.zeros(1)
    low, high = (float(values.min()), float(values.max())) if values.size else (0.0, 0.0)
    span = max(high - low, 0.02)
    band = max((_percentile_or_zero(b, 98.0) for b in bands), default=0.0)
    pad = max(0.15 * span, min(band, 2.0 * span))
    return low - pad, high + pad


def _percentile_or_zero(values: FloatArray, q: float) -> float:
    finite = values[np.isfinite(values)]
    return float(np.percentile(finite, q)) if finite.size else 0.0


def normalised_innovations(log: InnovationLog) -> FloatArray:
    """``innovation / sigma`` of the evaluated rows (not flagged invalid), finite entries only."""
    evaluated = log.status != InnovationStatus.INVALID
    with np.errstate(divide="ignore", invalid="ignore"):
        z = log.innovation[evaluated] / log.sigma[evaluated]
    result: FloatArray = z[np.isfinite(z)]
    return result


def _mean_nis(log: InnovationLog) -> float:
    evaluated = (log.status != InnovationStatus.INVALID) & np.isfinite(log.nis)
    return float(np.mean(log.nis[evaluated])) if np.any(evaluated) else math.nan


def _is_identity(evaluation: Evaluation) -> bool:
    tf = evaluation.transform
    return bool(np.allclose(tf.R_ref_est, np.eye(3)) and np.allclose(tf.t_ref, 0.0))


def _east_north(p_n: FloatArray) -> tuple[FloatArray, FloatArray]:
    keep = _thin(p_n.shape[0])
    return p_n[keep, 1], p_n[keep, 0]


def _thin(n: int) -> slice:
    """A stride that keeps at most about ``_MAX_LINE_POINTS`` points of a line."""
    return slice(None, None, max(1, math.ceil(n / _MAX_LINE_POINTS)))


def _seconds(t_ns: Int64Array, t0_ns: int) -> FloatArray:
    result: FloatArray = (np.asarray(t_ns, dtype=np.int64) - t0_ns).astype(np.float64) * 1e-9
    return result


def _new_figure(height_in: float) -> MplFigure:
    return MplFigure(
        figsize=(_WIDTH_IN, round(height_in * DPI) / DPI), dpi=DPI, layout="constrained"
    )


def _finish(fig: MplFigure, name: str, title: str, caption: str) -> Figure:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    width, height = (round(float(v)) for v in fig.get_size_inches() * DPI)
    return Figure(
        name=name,
        title=title,
        caption=caption,
        png=buffer.getvalue(),
        width_px=width,
        height_px=height,
    )
