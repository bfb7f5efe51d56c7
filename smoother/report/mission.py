"""The report of one reconstruction (``hydronav reconstruct`` and each mission of ``batch``):
the :data:`~smoother.pipeline.reconstruct.ReportWriter` the commands hand the pipeline."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from smoother.evaluation.reference import resolve_reference
from smoother.pipeline.reconstruct import ReportJob
from smoother.report.content import ReportInputs
from smoother.report.html import write_report


@dataclass(frozen=True)
class MissionReport:
    """Writes ``report.html`` of one estimate, evaluated against the simulator's
    ``truth.tum`` beside the bag when there is one; ``command`` is the command line
    the report names as its origin. Picklable, so batch workers can be given one."""

    command: str | None = None

    def __call__(self, out_dir: Path, job: ReportJob) -> None:
        """Write ``out_dir/report.html`` for ``job``."""
        reference, reference_note = resolve_reference(None, job.paths)
        write_report(
            out_dir,
            {job.estimator: job.estimate},
            reference=reference,
            data=job.data,
            config=job.config,
            inputs=ReportInputs.collect(
                job.paths, job.config.source, reference=reference_note, command=self.command
            ),
            run_times_s={job.estimator: job.run_time_s},
            verdicts={job.estimator: job.verdict},
            seabed=None if job.seabed is None else {job.estimator: job.seabed},
            terrain_loops=(
                None if job.terrain_loops is None else {job.estimator: job.terrain_loops}
            ),
        )
