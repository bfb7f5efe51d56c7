"""``hydronav reconstruct``: one mission's bags -> a trajectory with uncertainty.

The estimator registry :data:`ESTIMATORS` maps a name to ``"module:function"``
of an :class:`smoother.estimate.Estimator`; the module is imported only when
that estimator runs (the CLI starts fast, and an estimator's heavy
dependencies load only when used).

Adding an estimator is one line in :data:`ESTIMATORS`;
:data:`DEFAULT_ESTIMATOR` names the one used without ``--estimator``.

:func:`reconstruct_mission` is the library function behind the command (batch
runs call it): read the bags with the configuration, run the estimator, write
``trajectory.tum``, ``trajectory.csv``, the estimator's further files
(``Estimate.files``), optionally ``report.html``, and ``summary.json`` into a
folder, and return the summary. The summary holds the estimator's own facts
plus, for every estimator: ``duration_s`` (s), ``distance_m`` (horizontal
path length, m), ``dvl_availability`` (fraction of 1 s bins of the mission
with at least one valid DVL report outside the ``--dvl-outage`` windows; 0.0
when a configured DVL gave none, ``None`` without a DVL), ``mean_current_m_s``
(magnitude of the mean horizontal water current, m/s; ``None`` for
estimators without one),
``final_position_sigma_m`` (horizontal 1-sigma at the end, m),
``final_position_sigma_n_m`` (per NED axis), with a geodetic ``[origin]`` in the
config ``origin`` and ``final_position_geodetic`` (and the file
``trajectory_geodetic.csv``), timings per stage in
``timing_s`` (s), the options and the inputs.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import click
import numpy as np

from smoother import __version__
from smoother.cli_options import config_option, estimator_options, verbose_option
from smoother.config.model import Config
from smoother.config.tuning import tuning_to_toml
from smoother.errors import ConfigError
from smoother.estimate import (
    Estimate,
    Estimator,
    EstimatorOptions,
    write_estimate_files,
    write_summary,
    write_trajectory,
)
from smoother.geodetic import GEODETIC_CSV, geodetic_csv, ned_to_geodetic
from smoother.output import write_text_atomic
from smoother.progress import Progress
from smoother.streams import SensorData

#: name -> "module:function" of an :class:`~smoother.estimate.Estimator`.
ESTIMATORS: dict[str, str] = {
    "ekf-kinematic": "smoother.ekf.estimators:ekf_kinematic",
    "ekf-hydro": "smoother.ekf.estimators:ekf_hydro",
    "rts-kinematic": "smoother.ekf.estimators:rts_kinematic",
    "rts-hydro": "smoother.ekf.estimators:rts_hydro",
    "isam2": "smoother.graph.estimator:isam2",
}

#: The estimator ``hydronav reconstruct`` uses without ``--estimator``.
DEFAULT_ESTIMATOR = "isam2"

#: The estimators that start from ``EstimatorOptions.model_calibration`` (``--calibration``).
USES_MODEL_CALIBRATION: frozenset[str] = frozenset({"isam2"})


def get_estimator(name: str) -> Estimator:
    """The registered estimator ``name`` (its module imported now)."""
    target = ESTIMATORS.get(name)
    if target is None:
        raise ConfigError(
            f"unknown estimator {name!r}: choose one of {', '.join(sorted(ESTIMATORS))}"
        )
    module_name, _, attribute = target.partition(":")
    return cast(Estimator, getattr(importlib.import_module(module_name), attribute))


def dvl_availability(
    data: SensorData, config: Config, outages_s: Sequence[tuple[float, float]] = ()
) -> float | None:
    """Fraction of the mission's 1 s bins holding at least one valid DVL report outside the
    simulated outages ``outages_s`` ((start, end) s from the mission start).

    0.0 when the configuration has a DVL but no valid report arrived (an empty
    topic included); ``None`` only when there is no DVL (no DVL topic or sensor
    in the configuration and no DVL stream).
    """
    configured = config.sensors.dvl is not None or "dvl" in config.topics
    if data.dvl is None:
        return 0.0 if configured else None
    start, end = data.t_start_ns, data.t_end_ns
    bins = max(1, int(np.ceil((end - start) * 1e-9)))
    valid_t = data.dvl.t_ns[data.dvl.valid & ~data.dvl.in_outages(start, outages_s)]
    covered = np.unique(np.minimum((valid_t - start) // 1_000_000_000, bins - 1))
    return float(covered.shape[0] / bins)


def mean_current_m_s(estimate: Estimate) -> float | None:
    """Magnitude of the mean horizontal water current, m/s: ``|mean_k c_n[k, :2]|`` over the
    output stamps (the net drift the vehicle met); ``None`` when the estimator has no current."""
    if estimate.c_n is None or not len(estimate):
        return None
    return float(np.hypot(*np.mean(estimate.c_n[:, :2], axis=0)))


def mission_summary(
    estimate: Estimate, data: SensorData, config: Config, options: EstimatorOptions
) -> dict[str, Any]:
    """The estimator-independent part of ``summary.json``."""
    final_sigma_n = estimate.sigma_p_n[-1] if len(estimate) else np.full(3, np.nan)
    return {
        "duration_s": estimate.duration_s,
        "distance_m": estimate.distance_travelled_m(),
        "dvl_availability": dvl_availability(data, config, options.dvl_outages_s),
        "mean_current_m_s": mean_current_m_s(estimate),
        "final_position_sigma_m": estimate.final_horizontal_sigma_m() if len(estimate) else None,
        "final_position_sigma_n_m": final_sigma_n.tolist(),
        "outputs": len(estimate),
        **geodetic_summary(estimate, config),
    }


def geodetic_summary(estimate: Estimate, config: Config) -> dict[str, Any]:
    """``origin`` and ``final_position_geodetic`` ([latitude deg, longitude deg, height m])
    when the configuration has a geodetic ``[origin]``; nothing otherwise."""
    if config.origin is None:
        return {}
    final = ned_to_geodetic(estimate.p_n[-1:], config.origin)[0] if len(estimate) else None
    return {
        "origin": {
            "latitude_deg": config.origin.latitude_deg,
            "longitude_deg": config.origin.longitude_deg,
            "surface_height_m": config.origin.height_m,
        },
        "final_position_geodetic": None if final is None else final.tolist(),
    }


def run_estimator(
    data: SensorData,
    config: Config,
    estimator: str,
    options: EstimatorOptions,
    *,
    progress: Progress | None = None,
) -> Estimate:
    """Run the registered estimator on in-memory data."""
    return get_estimator(estimator)(data, config, options, progress=progress)


def reconstruct_mission(
    paths: Sequence[Path],
    config: Config,
    estimator: str,
    out_dir: Path,
    *,
    options: EstimatorOptions | None = None,
    progress: Progress | None = None,
    report: bool = False,
    command: str | None = None,
) -> dict[str, Any]:
    """Read ``paths`` (one mission), estimate, write the outputs into the existing folder
    ``out_dir`` and return the summary written to ``summary.json``.

    With ``report``, ``out_dir/report.html`` is written too: the one estimate,
    evaluated against the simulator's ``truth.tum`` beside the bag when there is
    one (``command``: the command line it names as its origin).
    """
    from smoother.bag import read_mission
    from smoother.bag.findings import repair_records
    from smoother.evaluation.reference import resolve_reference

    options = EstimatorOptions() if options is None else options
    estimate_fn = get_estimator(estimator)
    started = time.perf_counter()
    reference, reference_note = resolve_reference(None, paths) if report else (None, None)
    if progress is not None:
        progress.stage("read", total=None)
    mission = read_mission([Path(p) for p in paths], config)
    timing = {"read": time.perf_counter() - started}
    clock = time.perf_counter()
    estimate = estimate_fn(mission.data, config, options, progress=progress)
    timing["estimate"] = time.perf_counter() - clock
    if progress is not None:
        progress.stage("write", total=None)
    clock = time.perf_counter()
    write_trajectory(out_dir, estimate)
    write_estimate_files(out_dir, estimate)
    if config.origin is not None:
        write_text_atomic(
            Path(out_dir) / GEODETIC_CSV,
            geodetic_csv(estimate.t_ns, estimate.p_n, estimate.sigma_p_n, config.origin),
        )
    timing["write"] = time.perf_counter() - clock
    if report:
        from smoother.report.content import ReportInputs
        from smoother.report.html import write_report

        if progress is not None:
            progress.stage("report", total=None)
        clock = time.perf_counter()
        write_report(
            out_dir,
            {estimator: estimate},
            reference=reference,
            data=mission.data,
            config=config,
            inputs=ReportInputs.collect(
                paths, config.source, reference=reference_note, command=command
            ),
            run_times_s={estimator: timing["estimate"]},
        )
        timing["report"] = time.perf_counter() - clock
    timing["total"] = time.perf_counter() - started
    summary: dict[str, Any] = {
        **estimate.summary,
        **mission_summary(estimate, mission.data, config, options),
        "estimator": estimator,
        "repairs": repair_records(mission.report),
        "options": options.to_json(),
        "tuning": tuning_to_toml(config.tuning),
        "inputs": {
            "bags": [str(p) for p in paths],
            "config": None if config.source is None else str(config.source),
            "hydronav_version": __version__,
        },
        "timing_s": timing,
    }
    write_summary(out_dir, summary)
    return summary


@click.command("reconstruct")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@config_option
@click.option(
    "--estimator",
    default=None,
    help=f"One of the registered estimators (default {DEFAULT_ESTIMATOR}).",
)
@estimator_options(sensor_switches=True)
@click.option("--no-report", is_flag=True, help="Do not write report.html.")
@click.option(
    "-o",
    "--output",
    "output",
    required=True,
    type=click.Path(path_type=Path),
    help="Output folder (must not exist).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON on stdout.")
@verbose_option
def reconstruct(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    estimator: str | None,
    options: EstimatorOptions,
    no_report: bool,
    output: Path,
    quiet: bool,
    as_json: bool,
    verbose: int,
) -> None:
    """Estimate the trajectory of the mission in BAGS and write it to OUTPUT.

    OUTPUT gets trajectory.tum, trajectory.csv, the estimator's own files (the
    smoother's causal estimate, current, residuals, calibration), summary.json
    and report.html, written atomically (nothing is left behind if the run
    fails).
    """
    import json
    import shlex
    import sys

    from rich.console import Console

    from smoother.bag.findings import repairs_line
    from smoother.config.loader import load_config
    from smoother.output import atomic_output_dir
    from smoother.progress import configure_logging

    name = estimator or DEFAULT_ESTIMATOR
    get_estimator(name)  # unknown names fail before any work
    config = load_config(config_path)
    if options.model_calibration is not None and name not in USES_MODEL_CALIBRATION:
        users = ", ".join(sorted(USES_MODEL_CALIBRATION))
        click.echo(f"note: {name} does not use --calibration (only {users} does)", err=True)
    command = shlex.join(["hydronav", *sys.argv[1:]]) if sys.argv[1:] else None
    console = Console(stderr=True)
    configure_logging(verbose, console)
    with (
        Progress(enabled=not quiet, console=console) as progress,
        atomic_output_dir(output) as staging,
    ):
        summary = reconstruct_mission(
            bags,
            config,
            name,
            staging,
            options=options,
            progress=progress,
            report=not no_report,
            command=command,
        )
    if repairs := repairs_line(summary["repairs"]):
        click.echo(repairs, err=True)
    if as_json:
        click.echo(json.dumps(summary, sort_keys=True, default=str))
    elif not quiet:
        sigma = summary.get("final_position_sigma_m")
        click.echo(
            f"{name}: {summary['duration_s']:.1f} s, {summary['distance_m']:.1f} m travelled, "
            f"final horizontal sigma {'n/a' if sigma is None else f'{sigma:.2f} m'} -> {output}"
        )
