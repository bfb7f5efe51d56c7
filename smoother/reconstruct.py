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
(``Estimate.files``) and ``summary.json`` into a folder, and return the summary.
The summary holds the estimator's own facts plus, for every estimator:
``duration_s`` (s), ``distance_m`` (horizontal path length, m),
``dvl_availability`` (fraction of 1 s bins of the mission with at least one
valid DVL report), ``final_position_sigma_m`` (horizontal 1-sigma at the end,
m), ``final_position_sigma_n_m`` (per NED axis), timings in ``timing_s``, the
options and the inputs.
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
from smoother.config.model import Config
from smoother.errors import ConfigError, OutputError
from smoother.estimate import (
    Estimate,
    Estimator,
    EstimatorOptions,
    write_summary,
    write_trajectory,
)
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
DEFAULT_ESTIMATOR = "rts-kinematic"


def get_estimator(name: str) -> Estimator:
    """The registered estimator ``name`` (its module imported now)."""
    target = ESTIMATORS.get(name)
    if target is None:
        raise ConfigError(
            f"unknown estimator {name!r}: choose one of {', '.join(sorted(ESTIMATORS))}"
        )
    module_name, _, attribute = target.partition(":")
    return cast(Estimator, getattr(importlib.import_module(module_name), attribute))


def dvl_availability(data: SensorData) -> float | None:
    """Fraction of the mission's 1 s bins holding at least one valid DVL report (None: no DVL)."""
    if data.dvl is None:
        return None
    start, end = data.t_start_ns, data.t_end_ns
    bins = max(1, int(np.ceil((end - start) * 1e-9)))
    valid_t = data.dvl.t_ns[data.dvl.valid]
    covered = np.unique(np.minimum((valid_t - start) // 1_000_000_000, bins - 1))
    return float(covered.shape[0] / bins)


def mission_summary(estimate: Estimate, data: SensorData) -> dict[str, Any]:
    """The estimator-independent part of ``summary.json``."""
    final_sigma_n = estimate.sigma_p_n[-1] if len(estimate) else np.full(3, np.nan)
    return {
        "duration_s": estimate.duration_s,
        "distance_m": estimate.distance_travelled_m(),
        "dvl_availability": dvl_availability(data),
        "final_position_sigma_m": estimate.final_horizontal_sigma_m() if len(estimate) else None,
        "final_position_sigma_n_m": final_sigma_n.tolist(),
        "outputs": len(estimate),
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
) -> dict[str, Any]:
    """Read ``paths`` (one mission), estimate, write the outputs into the existing folder
    ``out_dir`` and return the summary written to ``summary.json``."""
    from smoother.bag import read_mission

    options = EstimatorOptions() if options is None else options
    estimate_fn = get_estimator(estimator)
    started = time.perf_counter()
    if progress is not None:
        progress.stage("read", total=None)
    mission = read_mission([Path(p) for p in paths], config)
    read_s = time.perf_counter() - started
    estimate = estimate_fn(mission.data, config, options, progress=progress)
    estimate_s = time.perf_counter() - started - read_s
    if progress is not None:
        progress.stage("write", total=None)
    write_trajectory(out_dir, estimate)
    for name, text in estimate.files.items():
        try:
            write_text_atomic(Path(out_dir) / name, text)
        except OSError as err:
            raise OutputError(f"cannot write {name} into {out_dir}: {err.strerror}") from err
    summary: dict[str, Any] = {
        **estimate.summary,
        **mission_summary(estimate, mission.data),
        "estimator": estimator,
        "options": options.to_json(),
        "inputs": {
            "bags": [str(p) for p in paths],
            "config": None if config.source is None else str(config.source),
            "hydronav_version": __version__,
        },
    }
    summary["timing_s"] = {
        "read": read_s,
        "estimate": estimate_s,
        "write": time.perf_counter() - started - read_s - estimate_s,
        "total": time.perf_counter() - started,
    }
    write_summary(out_dir, summary)
    return summary


def _parse_outage(text: str) -> tuple[float, float]:
    start, sep, end = text.partition(":")
    try:
        if not sep:
            raise ValueError
        window = (float(start), float(end))
    except ValueError as err:
        raise click.BadParameter(f"{text!r}: give START:END in seconds, e.g. 300:420") from err
    if not window[1] > window[0] >= 0.0:
        raise click.BadParameter(f"{text!r}: need 0 <= START < END")
    return window


@click.command("reconstruct")
@click.argument("bags", nargs=-1, required=True, type=click.Path(exists=True, path_type=Path))
@click.option(
    "--config",
    "config_path",
    required=True,
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Vehicle, sensor and topic configuration (TOML).",
)
@click.option(
    "--estimator",
    default=None,
    help=f"One of the registered estimators (default {DEFAULT_ESTIMATOR}).",
)
@click.option("--extended", is_flag=True, help="EKFs: add IMU bias states and innovation gating.")
@click.option(
    "--dvl/--no-dvl", "use_dvl", default=None, help="Fuse the DVL (default: the estimator's)."
)
@click.option("--no-mag", is_flag=True, help="Do not fuse the magnetometer.")
@click.option(
    "--hydro/--no-hydro",
    "use_hydro",
    default=None,
    help="Use the hydrodynamic model (default: the estimator's).",
)
@click.option(
    "--dvl-outage",
    "outages",
    multiple=True,
    metavar="START:END",
    help="Ignore DVL reports in this window (s from the start); repeatable.",
)
@click.option(
    "--rate",
    "output_rate_hz",
    type=click.FloatRange(min=0.0, min_open=True),
    default=10.0,
    show_default=True,
    help="Trajectory output rate, Hz.",
)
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
def reconstruct(
    *,
    bags: tuple[Path, ...],
    config_path: Path,
    estimator: str | None,
    extended: bool,
    use_dvl: bool | None,
    no_mag: bool,
    use_hydro: bool | None,
    outages: tuple[str, ...],
    output_rate_hz: float,
    output: Path,
    quiet: bool,
    as_json: bool,
) -> None:
    """Estimate the trajectory of the mission in BAGS and write it to OUTPUT.

    OUTPUT gets trajectory.tum, trajectory.csv and summary.json, written
    atomically (nothing is left behind if the run fails).
    """
    import json

    from smoother.config.loader import load_config
    from smoother.output import atomic_output_dir

    name = estimator or DEFAULT_ESTIMATOR
    get_estimator(name)  # unknown names fail before any work
    config = load_config(config_path)
    options = EstimatorOptions(
        extended=extended,
        use_dvl=use_dvl,
        use_hydro=use_hydro,
        use_mag=not no_mag,
        dvl_outages_s=tuple(_parse_outage(o) for o in outages),
        output_rate_hz=output_rate_hz,
    )
    with Progress(enabled=not quiet) as progress, atomic_output_dir(output) as staging:
        summary = reconstruct_mission(
            bags, config, name, staging, options=options, progress=progress
        )
    if as_json:
        click.echo(json.dumps(summary, sort_keys=True, default=str))
    elif not quiet:
        sigma = summary.get("final_position_sigma_m")
        click.echo(
            f"{name}: {summary['duration_s']:.1f} s, {summary['distance_m']:.1f} m travelled, "
            f"final horizontal sigma {'n/a' if sigma is None else f'{sigma:.2f} m'} -> {output}"
        )
