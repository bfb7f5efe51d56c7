"""Several estimators on the same mission's data: the runs of ``hydronav compare``.

Each run of :data:`COMPARE_RUNS` is a registered estimator with its options;
:func:`run_all` runs them in order or in worker processes, recording a failing
run's error (one line) and traceback instead of raising, so the others still
finish; :func:`write_run` writes one run's folder (``OUT/<run>/``), with its seabed map's
files and ``seabed`` summary entry when the run was mapped.
"""

from __future__ import annotations

import dataclasses
import logging
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from smoother.bag.trajectory_topic import read_trajectory_topic
from smoother.config.model import Config
from smoother.errors import ConfigError, HydronavError
from smoother.estimate import Estimate, EstimatorOptions
from smoother.evaluation.verdict import Verdict, judge
from smoother.mapping.seabed_map import MapOptions, SeabedMap, write_map
from smoother.output import write_text_atomic
from smoother.pipeline.folder import write_estimator_folder
from smoother.pipeline.registry import get_estimator
from smoother.pipeline.topic_run import topic_estimate, topic_label
from smoother.progress import Progress
from smoother.streams import SensorData

_LOG = logging.getLogger(__name__)

#: A failed run's folder holds only this file: the error, then its traceback.
ERROR_TXT = "error.txt"


@dataclass(frozen=True)
class ComparedRun:
    """One run of a comparison: a label (its folder and row), a registered estimator,
    and the options that differ from the comparison's common ones (``None``: the
    estimator's default)."""

    label: str
    estimator: str
    use_dvl: bool | None = None
    use_hydro: bool | None = None

    def options(self, common: EstimatorOptions) -> EstimatorOptions:
        """``common`` with this run's own choices applied."""
        return dataclasses.replace(
            common,
            use_dvl=common.use_dvl if self.use_dvl is None else self.use_dvl,
            use_hydro=common.use_hydro if self.use_hydro is None else self.use_hydro,
        )


#: The paper's two EKFs and their RTS smoothers, and the factor-graph smoother with
#: and without the DVL and with and without the hydrodynamic surge factor.
COMPARE_RUNS: tuple[ComparedRun, ...] = (
    ComparedRun("ekf-kinematic", "ekf-kinematic"),
    ComparedRun("ekf-hydro", "ekf-hydro"),
    ComparedRun("rts-kinematic", "rts-kinematic"),
    ComparedRun("rts-hydro", "rts-hydro"),
    ComparedRun("isam2", "isam2"),
    ComparedRun("isam2-no-dvl", "isam2", use_dvl=False),
    ComparedRun("isam2-no-hydro", "isam2", use_hydro=False),
)


@dataclass(frozen=True)
class RunOutcome:
    """What one run gave: an estimate and its verdict, or the error (one line) and its
    traceback."""

    run: ComparedRun
    options: EstimatorOptions
    estimate: Estimate | None
    error: str | None
    traceback: str | None
    run_time_s: float
    verdict: Verdict | None = None


def select_runs(labels: Sequence[str]) -> tuple[ComparedRun, ...]:
    """The runs named ``labels`` (all of :data:`COMPARE_RUNS` when empty), in the given order."""
    if not labels:
        return COMPARE_RUNS
    known = {run.label: run for run in COMPARE_RUNS}
    unknown = [label for label in labels if label not in known]
    if unknown:
        raise ConfigError(
            f"--estimator: unknown run {unknown[0]!r}: choose from {', '.join(known)}"
        )
    return tuple(known[label] for label in dict.fromkeys(labels))


def run_one(
    run: ComparedRun,
    data: SensorData,
    config: Config,
    common: EstimatorOptions,
    progress: Progress | None = None,
) -> RunOutcome:
    """Run one estimator; its failure (a known problem or a bug) is recorded, not raised."""
    options = run.options(common)
    started = time.perf_counter()
    estimate: Estimate | None = None
    error: str | None = None
    trace: str | None = None
    verdict: Verdict | None = None
    try:
        estimator = get_estimator(run.estimator)
        estimate = estimator(data, config, options, progress=progress)
        verdict = judge(estimate, data, config, options)
    except HydronavError as err:
        error, trace = str(err), traceback.format_exc()
    except Exception as err:  # a failing estimator must not stop the comparison
        error, trace = f"{type(err).__name__}: {err}", traceback.format_exc()
    return RunOutcome(
        run=run,
        options=options,
        estimate=estimate,
        error=error,
        traceback=trace,
        run_time_s=time.perf_counter() - started,
        verdict=verdict,
    )


def run_all(
    data: SensorData,
    config: Config,
    runs: Sequence[ComparedRun],
    common: EstimatorOptions,
    progress: Progress,
    *,
    jobs: int = 1,
) -> list[RunOutcome]:
    """Run every estimator on ``data``, in order, or ``jobs`` at a time in worker processes.

    In worker processes the estimators' own stages are not shown; the bar
    counts finished runs. A worker that dies (e.g. killed for memory) fails
    its run. Outcomes are returned in the order of ``runs``.
    """
    if jobs <= 1 or len(runs) <= 1:
        outcomes = []
        for run in runs:
            with progress.labelled(run.label):
                outcomes.append(run_one(run, data, config, common, progress))
            _log_outcome(outcomes[-1])
        return outcomes
    progress.stage("estimate", total=len(runs))
    with ProcessPoolExecutor(max_workers=min(jobs, len(runs))) as pool:
        futures = {pool.submit(run_one, run, data, config, common): run for run in runs}
        done: dict[str, RunOutcome] = {}
        for future in as_completed(futures):
            run = futures[future]
            try:
                done[run.label] = future.result()
            except BrokenProcessPool as err:
                done[run.label] = RunOutcome(
                    run=run,
                    options=run.options(common),
                    estimate=None,
                    error=f"the worker process running it died ({err}): run it alone with --jobs 1",
                    traceback=None,
                    run_time_s=float("nan"),
                )
            _log_outcome(done[run.label])
            progress.advance()
    return [done[run.label] for run in runs]


def topic_outcome(
    bags: Sequence[Path],
    topic: str,
    data: SensorData,
    config: Config,
    common: EstimatorOptions,
    *,
    msg_dir: Path | None = None,
) -> RunOutcome:
    """The recorded trajectory of ``topic`` as a run (:mod:`smoother.pipeline.topic_run`);
    its label is ``dvl-dead-reckoning`` for a DVL's own dead reckoning."""
    started = time.perf_counter()
    trajectory = read_trajectory_topic(bags, topic, msg_dir=msg_dir)
    estimate = topic_estimate(trajectory, data, config)
    run = ComparedRun(topic_label(trajectory), estimate.estimator)
    return RunOutcome(
        run=run,
        options=common,
        estimate=estimate,
        error=None,
        traceback=None,
        run_time_s=time.perf_counter() - started,
        verdict=judge(estimate, data, config, common),
    )


def _log_outcome(outcome: RunOutcome) -> None:
    if outcome.error is None:
        _LOG.info("%s finished in %.1f s", outcome.run.label, outcome.run_time_s)
        return
    _LOG.info("%s failed after %.1f s: %s", outcome.run.label, outcome.run_time_s, outcome.error)
    _LOG.debug("%s", outcome.traceback)


def write_run(
    folder: Path,
    outcome: RunOutcome,
    data: SensorData,
    config: Config,
    *,
    seabed: SeabedMap | None = None,
    map_options: MapOptions | None = None,
) -> None:
    """Write one run's folder ``folder`` (new): the estimator's output folder
    (:func:`~smoother.pipeline.folder.write_estimator_folder`), or ``error.txt`` with the
    error and its traceback for a failed run. With ``seabed`` (the run's map), also the
    map's files and the summary's ``seabed`` entry
    (:func:`~smoother.mapping.seabed_map.write_map` with ``map_options``)."""
    folder.mkdir()
    if outcome.estimate is None:
        write_text_atomic(folder / ERROR_TXT, f"{outcome.error}\n\n{outcome.traceback or ''}")
        return
    fields: dict[str, object] = {
        "run": outcome.run.label,
        "timing_s": {"total": outcome.run_time_s},
    }
    if seabed is not None:
        fields["seabed"] = write_map(folder, seabed, config, map_options)
    write_estimator_folder(
        folder,
        outcome.estimate,
        estimator=outcome.run.estimator,
        data=data,
        config=config,
        options=outcome.options,
        fields=fields,
        verdict=outcome.verdict,
    )
