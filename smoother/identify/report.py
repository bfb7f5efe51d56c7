"""The fit report of ``hydronav calibrate model``: one HTML page (:mod:`smoother.report.page`).

Sections: the parameters (configured, identified, 1-sigma, what the data say, the unknown
each correlates with most), the separability warnings, the impulse residuals per axis
and mission (RMS, identified against configured), the open-loop replays against the DVL
(surge and sway RMS of both models on every mission, held-out ones marked), the
nuisances (current, residual DVL calibration), and figures of the residuals and of the
replayed surge.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from smoother.identify.fit import Status
from smoother.identify.output import FORCE_REFERENCE, format_value
from smoother.identify.parameters import AXES
from smoother.identify.run import Identification, MissionReplays
from smoother.report.figures import Figure
from smoother.report.page import Line, Page, Panel, Table, line_figure, write_page

_AXIS_UNITS = ("N s",) * 3 + ("N m s",) * 3


def fit_page(identification: Identification, *, config_name: str, command: str | None) -> Page:
    """The report page of ``identification`` (module docstring)."""
    fit = identification.fit
    inputs = [("configuration", config_name), ("created", identification.created_utc)]
    inputs += [("mission", m) for m in identification.missions]
    inputs += [("held out", m) for m in identification.held_out]
    if command:
        inputs.append(("command", command))
    return Page(
        title=f"Identified model of {identification.config.vehicle.name}",
        lede=(
            "Least squares on the impulse balance of eq. 5b over windows of the smoothed "
            "missions (DVL and IMU), with the water current and the smoother's residual DVL "
            "calibration as nuisances; sigmas from the sandwich covariance.",
            FORCE_REFERENCE,
        ),
        warnings=fit.warnings,
        tables=(
            _parameter_table(identification),
            _residual_table(identification),
            _replay_table(identification.replays),
            _nuisance_table(identification),
        ),
        figures=(
            _residual_figure(identification),
            *(_replay_figure(i, r) for i, r in enumerate(identification.replays, start=1)),
        ),
        inputs=tuple(inputs),
    )


def write_fit_report(
    path: Path, identification: Identification, *, config_name: str, command: str | None
) -> None:
    """Write the fit report to ``path`` (atomically)."""
    write_page(path, fit_page(identification, config_name=config_name, command=command))


def _parameter_table(identification: Identification) -> Table:
    rows = []
    for e in identification.fit.estimates:
        held = e.status is Status.NOT_EXCITED
        rows.append(
            (
                e.parameter.name,
                e.parameter.unit,
                f"{e.parameter.configured:.5g}",
                "as configured" if held else format_value(e.value, e.sigma),
                e.status.value,
                "" if held or e.partner is None else f"{e.partner} ({e.correlation:+.2f})",
            )
        )
    return Table(
        title="Parameters",
        header=(
            "parameter",
            "unit",
            "configured",
            "identified, 1-sigma",
            "data",
            "correlates most with",
        ),
        rows=tuple(rows),
        note="Not excited: the data do not see the parameter; it keeps its configured value.",
    )


def _residual_table(identification: Identification) -> Table:
    fit = identification.fit
    rows = []
    for source, identified, configured in zip(
        identification.missions, fit.residuals, identification.configured_residuals, strict=True
    ):
        cells = [source]
        for axis in range(6):
            rms_id = float(np.sqrt(np.mean(identified[:, axis] ** 2)))
            rms_cfg = float(np.sqrt(np.mean(configured[:, axis] ** 2)))
            cells.append(f"{rms_id:.3g} ({rms_cfg:.3g})")
        rows.append(tuple(cells))
    return Table(
        title="Impulse residuals per axis, RMS over the windows",
        header=("mission", *(f"{a} [{u}]" for a, u in zip(AXES, _AXIS_UNITS, strict=True))),
        rows=tuple(rows),
        note="Identified model (configured model in brackets, with the smoother's current).",
    )


def _replay_table(replays: tuple[MissionReplays, ...]) -> Table:
    rows = tuple(
        (
            r.source + (" (held out)" if r.held_out else ""),
            f"{r.identified.surge_rms:.4f}",
            f"{r.configured.surge_rms:.4f}",
            f"{r.identified.sway_rms:.4f}",
            f"{r.configured.sway_rms:.4f}",
            f"{r.identified.c_ne[0]:+.3f}, {r.identified.c_ne[1]:+.3f}",
        )
        for r in replays
    )
    return Table(
        title="Open-loop replay against the DVL",
        header=(
            "mission",
            "surge RMS identified [m/s]",
            "configured",
            "sway RMS identified [m/s]",
            "configured",
            "fitted current N, E [m/s]",
        ),
        rows=rows,
        note=(
            "The model runs from the thruster inputs alone; a constant current is fitted "
            "between its through-water velocity and the DVL's over ground."
        ),
    )


def _nuisance_table(identification: Identification) -> Table:
    rows = []
    for n in identification.fit.nuisances:
        speed = np.hypot(n.c_ne[:, 0], n.c_ne[:, 1])
        rows.append(
            (
                n.source,
                f"{np.mean(n.c_ne[:, 0]):+.3f}, {np.mean(n.c_ne[:, 1]):+.3f}",
                f"{np.min(speed):.3f}-{np.max(speed):.3f}",
                f"{100.0 * n.scale:+.3f}",
                ", ".join(f"{np.rad2deg(a):+.2f}" for a in n.boresight),
            )
        )
    return Table(
        title="Nuisances",
        header=(
            "mission",
            "mean current N, E [m/s]",
            "current speed at the knots [m/s]",
            "residual DVL scale [%]",
            "residual DVL boresight roll, pitch, yaw [deg]",
        ),
        rows=tuple(rows),
    )


def _residual_figure(identification: Identification) -> Figure:
    fit = identification.fit
    panels = []
    for axis in range(6):
        lines = []
        for k, (t, identified, configured) in enumerate(
            zip(fit.window_t_s, fit.residuals, identification.configured_residuals, strict=True)
        ):
            suffix = f" ({k + 1})" if len(fit.residuals) > 1 else ""
            lines.append(Line(f"configured{suffix}", t, configured[:, axis], "-"))
            lines.append(Line(f"identified{suffix}", t, identified[:, axis], "-"))
        panels.append(Panel(f"{AXES[axis]} [{_AXIS_UNITS[axis]}]", tuple(lines)))
    return line_figure(
        "residuals",
        "Impulse residuals",
        "Per window (about 1 s) and axis: M (nu_r(t_e) - nu_r(t_s)) - int n dt, configured "
        "and identified model; missions numbered in the order given.",
        tuple(panels),
    )


def _replay_figure(number: int, replays: MissionReplays) -> Figure:
    t0 = replays.identified.t_ns[0]
    t = (replays.identified.t_ns - t0).astype(np.float64) * 1e-9
    panel = Panel(
        "surge [m/s]",
        (
            Line("DVL", t, replays.identified.u_dvl, "-"),
            Line("configured model", t, replays.configured.u_model, "--"),
            Line("identified model", t, replays.identified.u_model, "-"),
        ),
    )
    held = " (held out)" if replays.held_out else ""
    return line_figure(
        f"replay-{number}",
        f"Open-loop surge: {replays.source}{held}",
        "The models' surge from the thruster inputs alone (plus the fitted current) against "
        "the DVL's.",
        (panel,),
    )
