"""What a report holds: evaluations of every estimate, the figures, the inputs, and notes.

:func:`build_content` evaluates each estimate against the reference (when one
is given), runs the hydrodynamic model open loop for the model figures (when
the mission has thruster inputs) and draws every figure the data allows; what
it leaves out, and why, becomes a note in the report.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smoother import __version__
from smoother.config.model import Config
from smoother.errors import HydronavError
from smoother.estimate import Estimate
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.metrics import Evaluation, evaluate_estimate
from smoother.evaluation.model_replay import (
    dvl_body_velocity,
    gyro_rates_b,
    replay_model,
    surge_rms_difference,
)
from smoother.evaluation.reference import Reference
from smoother.evaluation.verdict import Verdict
from smoother.mapping.seabed_map import SeabedMap
from smoother.report import figures
from smoother.report import seabed as seabed_figures
from smoother.streams import SensorData

_LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReportInputs:
    """Where a report's results came from, printed in its inputs table.

    ``config_sha256`` is the SHA-256 of the configuration file's bytes;
    ``reference`` says which reference was used and how it was chosen.
    """

    bags: tuple[str, ...]
    config_path: str | None
    config_sha256: str | None
    reference: str | None
    hydronav_version: str
    created_utc: str
    command: str | None = None

    @classmethod
    def collect(
        cls,
        bags: Sequence[Path | str],
        config_path: Path | None,
        *,
        reference: str | None = None,
        command: str | None = None,
    ) -> ReportInputs:
        """Inputs of a run now: hashes the config file, stamps the UTC time and version."""
        digest = None
        if config_path is not None:
            try:
                digest = hashlib.sha256(Path(config_path).read_bytes()).hexdigest()
            except OSError as err:
                raise HydronavError(
                    f"cannot read the configuration {config_path} to hash it: {err.strerror}"
                ) from err
        return cls(
            bags=tuple(str(b) for b in bags),
            config_path=None if config_path is None else str(config_path),
            config_sha256=digest,
            reference=reference,
            hydronav_version=__version__,
            created_utc=dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
            command=command,
        )

    def as_dict(self) -> dict[str, object]:
        """Plain values for JSON."""
        return {
            "bags": list(self.bags),
            "config": self.config_path,
            "config_sha256": self.config_sha256,
            "reference": self.reference,
            "hydronav_version": self.hydronav_version,
            "created_utc": self.created_utc,
            "command": self.command,
        }


@dataclass(frozen=True)
class ReportContent:
    """Everything :mod:`smoother.report.html` renders."""

    title: str
    estimates: Mapping[str, Estimate]
    evaluations: Mapping[str, Evaluation]
    unevaluated: Mapping[str, str]
    failures: Mapping[str, str]
    run_times_s: Mapping[str, float]
    reference: Reference | None
    alignment: Alignment
    inputs: ReportInputs
    figures: tuple[figures.Figure, ...]
    notes: tuple[str, ...] = field(default=())
    verdicts: Mapping[str, Verdict] = field(default_factory=dict)
    repairs: tuple[str, ...] = field(default=())
    seabed: Mapping[str, SeabedMap] = field(default_factory=dict)
    terrain_loops: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    t0_ns: int = 0


def evaluate_all(
    estimates: Mapping[str, Estimate], reference: Reference | None, alignment: Alignment
) -> tuple[dict[str, Evaluation], dict[str, str]]:
    """Evaluations per estimator, and the estimators that could not be evaluated (why)."""
    evaluations: dict[str, Evaluation] = {}
    problems: dict[str, str] = {}
    if reference is None:
        return evaluations, problems
    for name, estimate in estimates.items():
        try:
            evaluations[name] = evaluate_estimate(estimate, reference, alignment)
        except HydronavError as err:
            problems[name] = str(err)
    return evaluations, problems


def build_content(
    estimates: Mapping[str, Estimate],
    *,
    reference: Reference | None,
    data: SensorData,
    config: Config,
    inputs: ReportInputs,
    alignment: Alignment = Alignment.NONE,
    failures: Mapping[str, str] | None = None,
    run_times_s: Mapping[str, float] | None = None,
    verdicts: Mapping[str, Verdict] | None = None,
    seabed: Mapping[str, SeabedMap] | None = None,
    notes: Sequence[str] = (),
    terrain_loops: Mapping[str, Mapping[str, Any]] | None = None,
) -> ReportContent:
    """Evaluate ``estimates`` against ``reference`` and draw the report's figures.

    ``failures`` are estimators that did not produce an estimate (name -> error);
    ``run_times_s`` their wall times, for the metrics table; ``verdicts`` the verdict on
    each estimate against its own inputs (:func:`smoother.evaluation.verdict.judge`),
    shown at the top and per row; ``seabed`` the seabed maps per estimator (the map and
    crossover figures of each, and the crossover table); ``terrain_loops`` the
    ``terrain_loops`` summary entries per estimator (docs/terrain-loops.md); ``notes`` the
    caller's own notes, shown before those the report adds.
    """
    notes = list(notes)
    failed = dict(failures or {})
    evaluations, problems = evaluate_all(estimates, reference, alignment)
    colours = figures.estimator_colours([*estimates, *failed])
    t0 = data.t_start_ns
    drawn: list[figures.Figure] = []
    if estimates:
        drawn.append(figures.top_view(estimates, evaluations, reference, colours))
        drawn.append(figures.position_errors(estimates, evaluations, t0, colours))
    else:
        notes.append("No estimator produced a trajectory: there is nothing to plot.")
    drawn.extend(_model_figures(estimates, data, config, notes))
    if any(e.c_n is not None for e in estimates.values()):
        drawn.append(figures.water_current(estimates, reference, t0, colours))
    else:
        notes.append("No estimator here estimates the water current: its figure is left out.")
    drawn.append(figures.dvl_timeline(data.dvl, estimates, t0, data.t_end_ns, colours))
    if any(e.innovations for e in estimates.values()):
        drawn.append(figures.innovation_histograms(estimates, colours))
    else:
        notes.append("No estimator logged innovations: the histograms are left out.")
    maps = dict(seabed or {})
    drawn.extend(_seabed_figures(maps, estimates, colours))
    if reference is None:
        notes.append("No reference was given: the metrics are the estimators' own summaries.")
    return ReportContent(
        title=f"hydronav report: {data.source}",
        estimates=estimates,
        evaluations=evaluations,
        unevaluated=problems,
        failures=failed,
        run_times_s=dict(run_times_s or {}),
        verdicts=dict(verdicts or {}),
        reference=reference,
        alignment=alignment,
        inputs=inputs,
        figures=tuple(drawn),
        notes=tuple(notes),
        repairs=data.notes,
        seabed=maps,
        terrain_loops=dict(terrain_loops or {}),
        t0_ns=t0,
    )


def _seabed_figures(
    maps: Mapping[str, SeabedMap], estimates: Mapping[str, Estimate], colours: Mapping[str, str]
) -> list[figures.Figure]:
    """One map: its bathymetry and offsets; several (a comparison): the maps side by side
    and every estimator's determined offsets in one figure."""
    mapped = {name: m for name, m in maps.items() if name in estimates}
    if len(mapped) == 1:
        name, seabed_map = next(iter(mapped.items()))
        out = [seabed_figures.bathymetry_figure(seabed_map, estimates[name])]
        if seabed_map.crossings:
            out.append(seabed_figures.offsets_figure(seabed_map))
        return out
    if not mapped:
        return []
    out = [seabed_figures.bathymetry_panels(mapped, estimates)]
    if any(m.crossings for m in mapped.values()):
        out.append(seabed_figures.offsets_comparison_figure(mapped, colours))
    return out


def _model_figures(
    estimates: Mapping[str, Estimate], data: SensorData, config: Config, notes: list[str]
) -> list[figures.Figure]:
    """Figs. 4 and 5 of the paper: the model run open loop against the DVL and the gyro."""
    if data.thrusters is None or len(data.thrusters) < 2:
        notes.append("The mission has no thruster inputs: the model figures are left out.")
        return []
    first = next(iter(estimates.values()), None)
    q0 = None if first is None else first.q_nb_wxyz[0]
    _LOG.info("replaying the hydrodynamic model over %d thruster inputs", len(data.thrusters))
    replay = replay_model(config.vehicle, data.thrusters, q0_nb_wxyz=q0, fins=data.fins)
    out: list[figures.Figure] = []
    if data.dvl is not None and config.sensors.dvl is not None and data.dvl.valid.any():
        dvl_v = dvl_body_velocity(data.dvl, data.imu, config)
        out.append(
            figures.surge_model_vs_dvl(
                replay, dvl_v, data.t_start_ns, surge_rms_difference(replay, dvl_v)
            )
        )
    else:
        notes.append("The mission has no valid DVL report: the surge figure is left out.")
    r_gyro = gyro_rates_b(data.imu, config)[:, 2]
    out.append(figures.yaw_rate_model_vs_gyro(replay, data.imu.t_ns, r_gyro, data.t_start_ns))
    return out
