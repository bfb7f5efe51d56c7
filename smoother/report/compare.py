"""``hydronav compare`` as a library call: every estimator on the same mission, metrics
and one report.

The bags are read once; each run (:data:`smoother.pipeline.runs.COMPARE_RUNS`, an
estimator of the registry with its options) estimates the trajectory from the same
:class:`~smoother.streams.SensorData`. A run that fails gets its row with the
error (and ``OUT/<run>/error.txt`` with the traceback); the others still
finish. ``OUT`` receives, atomically: one folder per run
(:func:`smoother.pipeline.runs.write_run`), ``metrics.json``, ``metrics.csv`` and
``report.html``.

When the DVL's messages carry beam ranges and the ``hydronav[3d]`` extra is installed,
every estimate is also mapped (:func:`smoother.pipeline.seabed.map_estimates`): each run's
folder gets its seabed files and ``seabed`` summary entry, and the report its seabed
section, whose crossover check compares the estimators without a reference (the EKF
against the smoother: two passes over the same seabed disagree by the difference of their
navigation errors). Otherwise the report says why there is no map.

Without a reference path, a simulator ``truth.tum`` beside the (first) bag is
used and the report says so.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from smoother.errors import HydronavError
from smoother.estimate import EstimatorOptions
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.reference import Reference, SurveyedPath, resolve_reference
from smoother.pipeline.runs import COMPARE_RUNS, ComparedRun, run_all, topic_outcome, write_run
from smoother.progress import Progress

if TYPE_CHECKING:  # the report (matplotlib) loads only when a comparison runs
    from smoother.mapping.seabed_map import SeabedMap
    from smoother.report.content import ReportContent

_LOG = logging.getLogger(__name__)


def compare_mission(
    bags: Sequence[Path],
    config_path: Path,
    out_dir: Path,
    *,
    runs: Sequence[ComparedRun] = COMPARE_RUNS,
    common: EstimatorOptions | None = None,
    reference_path: Path | None = None,
    alignment: Alignment = Alignment.NONE,
    msg_dir: Path | None = None,
    progress: Progress | None = None,
    command: str | None = None,
    jobs: int = 1,
    overwrite: bool = False,
    reference_topic: str | None = None,
    map_seabed: bool = True,
) -> ReportContent:
    """Read, run every estimator, evaluate and write everything into ``out_dir`` (atomically).

    ``jobs`` runs that many estimators at once in worker processes (each holds
    a copy of the data); ``overwrite`` replaces an existing ``out_dir``; ``map_seabed``
    maps every estimate's seabed when the mission allows it (module docstring);
    ``reference_topic``: a trajectory recorded in the bag (a DVL's dead reckoning) shown
    as one more run (:mod:`smoother.pipeline.topic_run`).
    Returns the report content (metrics rows via :mod:`smoother.report.tables`).
    """
    from smoother.bag import read_mission
    from smoother.config.loader import load_config
    from smoother.mapping.seabed_map import MapOptions
    from smoother.output import atomic_output_dir
    from smoother.pipeline.seabed import map_estimates, unmappable
    from smoother.report.content import ReportInputs, build_content
    from smoother.report.html import write_report_html
    from smoother.report.tables import write_metrics

    progress = progress if progress is not None else Progress(enabled=False)
    common = common if common is not None else EstimatorOptions()
    config = load_config(config_path)
    reference, reference_note = resolve_reference(reference_path, bags)
    _check_alignment(alignment, reference)
    if reference_note is not None:
        _LOG.info("reference: %s", reference_note)
    with atomic_output_dir(out_dir, overwrite=overwrite) as staging:
        progress.stage("read", total=None)
        mission = read_mission(
            [Path(b) for b in bags], config, msg_dir=msg_dir, progress=progress.update
        )
        outcomes = run_all(mission.data, config, runs, common, progress, jobs=jobs)
        estimated = {o.run.label: o.estimate for o in outcomes if o.estimate is not None}
        if reference_topic is not None:
            outcomes.append(
                topic_outcome(
                    [Path(b) for b in bags],
                    reference_topic,
                    mission.data,
                    config,
                    common,
                    msg_dir=msg_dir,
                )
            )
        estimates = {o.run.label: o.estimate for o in outcomes if o.estimate is not None}
        map_options = MapOptions()
        reason = unmappable(mission.data, config) if map_seabed else None
        maps: dict[str, SeabedMap] = {}
        map_errors: dict[str, str] = {}
        if map_seabed and reason is None:  # the estimators' runs (not a recorded trajectory)
            progress.stage("map", total=None)
            maps, map_errors = map_estimates(estimated, mission.data, config, map_options)
        progress.stage("write", total=len(outcomes) + 1)
        for outcome in outcomes:
            label = outcome.run.label
            write_run(
                staging / label,
                outcome,
                mission.data,
                config,
                seabed=maps.get(label),
                map_options=map_options,
            )
            progress.advance()
        notes = [] if reason is None else [f"No seabed map: {reason}."]
        notes.extend(f"No seabed map of {name}: {error}." for name, error in map_errors.items())
        content = build_content(
            estimates,
            reference=reference,
            data=mission.data,
            config=config,
            inputs=ReportInputs.collect(
                bags, config_path, reference=reference_note, command=command
            ),
            alignment=alignment,
            failures={o.run.label: o.error for o in outcomes if o.error is not None},
            run_times_s={o.run.label: o.run_time_s for o in outcomes},
            verdicts={o.run.label: o.verdict for o in outcomes if o.verdict is not None},
            seabed=maps,
            notes=notes,
        )
        write_metrics(staging, content)
        write_report_html(staging, content)
        progress.advance()
    return content


def _check_alignment(alignment: Alignment, reference: Reference | None) -> None:
    if alignment is Alignment.NONE:
        return
    if reference is None:
        raise HydronavError(
            "--align needs a reference: give --reference FILE (no truth.tum beside the bag)"
        )
    if isinstance(reference, SurveyedPath):
        raise HydronavError(
            f"--align needs a timed reference; {reference.description} is an untimed path: "
            "drop --align or give a TUM trajectory"
        )
