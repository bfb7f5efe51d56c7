"""One mission's bags -> an estimator's output folder: the library behind ``hydronav
reconstruct`` and every mission of ``hydronav batch``.

:func:`reconstruct_mission` reads the bags with the configuration, runs the
registered estimator, optionally has a report written
(:data:`ReportWriter`: the report layer provides one, the pipeline does not
import it), writes the folder (:func:`smoother.pipeline.folder.write_estimator_folder`)
and returns a :class:`Reconstruction`. Its summary adds to the folder's common facts
the repairs and drops ingestion made to the recorded data (``repairs``, the records
``hydronav inspect`` shows), the tuning the run used (``tuning``), the inputs
(``inputs``: bags, config, hydronav version) and the time per stage (``timing_s``:
read, estimate, verdict, report, write, total; s).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smoother import __version__
from smoother.config.model import Config
from smoother.config.tuning import tuning_to_toml
from smoother.estimate import Estimate, EstimatorOptions
from smoother.evaluation.verdict import Verdict, judge
from smoother.mapping.seabed_map import MapOptions, SeabedMap, write_map
from smoother.pipeline.adapt import estimate_with_adapted_noise
from smoother.pipeline.folder import write_estimator_folder
from smoother.pipeline.registry import get_estimator
from smoother.pipeline.timing import StageClock
from smoother.progress import Progress
from smoother.streams import SensorData

if TYPE_CHECKING:  # the smoother (gtsam) loads only when terrain loops are asked for
    from smoother.pipeline.terrain_loops import TerrainLoopOptions, TerrainLoopRun


@dataclass(frozen=True)
class ReportJob:
    """What a report of one reconstruction is made from: the estimate of ``estimator``
    (run in ``run_time_s``) and its verdict, the mission's data and configuration, the
    bags read, the seabed map and the terrain loop closures' summary entry if any."""

    estimator: str
    estimate: Estimate
    verdict: Verdict
    data: SensorData
    config: Config
    paths: tuple[Path, ...]
    run_time_s: float
    seabed: SeabedMap | None = None
    terrain_loops: dict[str, Any] | None = None


#: Writes ``report.html`` of a :class:`ReportJob` into the given folder
#: (:func:`smoother.report.html.write_mission_report` is the product's).
ReportWriter = Callable[[Path, ReportJob], None]


@dataclass(frozen=True)
class Reconstruction:
    """A finished reconstruction: the estimate, its verdict and the summary written to
    ``summary.json``."""

    estimate: Estimate
    verdict: Verdict
    summary: dict[str, Any]


def reconstruct_mission(
    paths: Sequence[Path],
    config: Config,
    estimator: str,
    out_dir: Path,
    *,
    options: EstimatorOptions | None = None,
    progress: Progress | None = None,
    report: ReportWriter | None = None,
    adapt_noise: bool = False,
    seabed: MapOptions | None = None,
    terrain_loops: TerrainLoopOptions | None = None,
) -> Reconstruction:
    """Read ``paths`` (one mission), estimate with ``estimator``, write the outputs into the
    existing folder ``out_dir`` (with ``report``, ``report.html`` too; with ``seabed``, the
    seabed map's files and summary entry, :mod:`smoother.pipeline.seabed`) and return
    them.

    ``adapt_noise``: the noise scaled to fit the recording
    (:func:`smoother.pipeline.adapt.estimate_with_adapted_noise`); the summary then has
    ``noise_scales`` and ``noise_runs``, and the verdict judges the adapted run.

    ``terrain_loops``: the smoother with terrain loop closures
    (:func:`smoother.pipeline.terrain_loops.smooth_with_terrain_loops`; ``isam2`` only,
    not with ``adapt_noise``); the summary then has ``terrain_loops``, and with
    ``seabed`` the map written is the final round's.
    """
    from smoother.bag import read_mission
    from smoother.bag.findings import repair_records
    from smoother.graph.estimator import smoother_options
    from smoother.pipeline.seabed import check_extra, map_into, with_beam_tilt

    options = EstimatorOptions() if options is None else options
    estimate_fn = get_estimator(estimator)
    if terrain_loops is not None:
        from smoother.pipeline.terrain_loops import check_terrain_loops

        check_terrain_loops(estimator, adapt_noise=adapt_noise)
        if seabed is not None:
            terrain_loops = replace(terrain_loops, map=seabed)
    if seabed is not None:
        check_extra()  # fail before the work, in one line
    clock = StageClock()
    bags = tuple(Path(p) for p in paths)
    if progress is not None:
        progress.stage("read", total=None)
    with clock.stage("read"):
        mission = read_mission(list(bags), config)
    data, used_config = mission.data, config
    adapted: dict[str, Any] = {}
    loops: TerrainLoopRun | None = None
    loops_entry: dict[str, Any] | None = None
    with clock.stage("estimate"):
        if terrain_loops is not None:
            from smoother.pipeline.terrain_loops import smooth_with_terrain_loops

            loops = smooth_with_terrain_loops(
                data, config, options, terrain_loops, progress=progress
            )
            estimate = loops.estimate
            loops_entry = loops.to_json()
            adapted = {"terrain_loops": loops_entry}
        elif adapt_noise:
            run = estimate_with_adapted_noise(data, config, estimator, options, progress=progress)
            estimate, data, used_config = run.estimate, run.data, run.config
            adapted = {"noise_scales": run.scales.to_json(), "noise_runs": run.runs}
        else:
            estimate = estimate_fn(data, config, options, progress=progress)
    with clock.stage("verdict"):
        verdict = judge(estimate, data, used_config, options)
    seabed_map: SeabedMap | None = None
    seabed_fields: dict[str, Any] = {}
    if seabed is not None:
        if progress is not None:
            progress.stage("map", total=None)
        with clock.stage("map"):
            if loops is None:
                seabed_map, seabed_fields["seabed"] = map_into(
                    out_dir, estimate, data, used_config, seabed
                )
            else:
                seabed_map = loops.seabed
                seabed_fields["seabed"] = write_map(out_dir, seabed_map, used_config, seabed)
            prior = smoother_options(options, used_config).boresight_prior()
            estimate = with_beam_tilt(estimate, seabed_map, used_config, prior)
    if report is not None:
        if progress is not None:
            progress.stage("report", total=None)
        job = ReportJob(
            estimator,
            estimate,
            verdict,
            data,
            used_config,
            bags,
            clock.seconds("estimate"),
            seabed_map,
            loops_entry,
        )
        with clock.stage("report"):
            report(out_dir, job)
    if progress is not None:
        progress.stage("write", total=None)
    summary = write_estimator_folder(
        out_dir,
        estimate,
        estimator=estimator,
        data=data,
        config=used_config,
        options=options,
        fields={
            **adapted,
            "repairs": repair_records(mission.report),
            "tuning": tuning_to_toml(config.tuning),
            "inputs": {
                "bags": [str(p) for p in bags],
                "config": None if config.source is None else str(config.source),
                "hydronav_version": __version__,
            },
            **seabed_fields,
        },
        clock=clock,
        verdict=verdict,
    )
    return Reconstruction(estimate=estimate, verdict=verdict, summary=summary)
