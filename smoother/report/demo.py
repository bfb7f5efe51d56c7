"""The main job on a demonstration mission: every estimator against the truth, one report.

:func:`run_demo` is ``hydronav demo`` (and so ``make demo``). The mission is a
sample folder as ``hydronav simulate`` writes one (``mission/``,
``config.toml``, ``truth.tum`` beside it; ``make demo`` passes
``data/sample/lake-transect``), or, without one, the ``lake-transect``
scenario simulated with seed 1 into ``OUT/simulated/`` (what an installed
wheel does: it needs no file of the checkout), with the A50 DVL message as the
sample has it: its beam ranges give the report's seabed map. The comparison goes to
``OUT/compare/`` (``report.html``, ``metrics.json``, ``metrics.csv``, one
folder per estimator). ``OUT`` is written atomically; an earlier demo output in
the same place is replaced, any other existing folder is left alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from smoother.errors import ScenarioError
from smoother.output import atomic_output_dir
from smoother.pipeline.runs import ComparedRun
from smoother.progress import Progress
from smoother.report.compare import compare_mission
from smoother.report.content import ReportContent
from smoother.simulate.options import DvlMessage
from smoother.simulate.recording import write_mission

#: The scenario, seed and DVL message of the demonstration mission (those of
#: data/sample/lake-transect).
SCENARIO, SEED, DVL_MESSAGE = "lake-transect", 1, DvlMessage.A50
#: Where the report lands inside the demo folder.
REPORT = Path("compare") / "report.html"


def is_earlier_demo(out: Path) -> bool:
    """Whether ``out`` is the output of an earlier demo (which a new one may replace)."""
    return out.is_dir() and (out / REPORT).is_file()


def run_demo(
    out: Path,
    *,
    sample: Path | None = None,
    duration_s: float | None = None,
    runs: Sequence[ComparedRun],
    jobs: int = 1,
    progress: Progress | None = None,
    command: str | None = None,
) -> ReportContent:
    """Compare ``runs`` on the demonstration mission into ``out`` (see the module doc).

    ``duration_s`` shortens the simulated mission (it does not apply to a ``sample``).
    Returns the report content; the report is ``out / REPORT``.
    """
    if sample is not None:
        if duration_s is not None:
            raise ScenarioError("--duration shortens the simulated mission: not with --sample")
        for needed in ("mission", "config.toml"):
            if not (sample / needed).exists():
                raise ScenarioError(
                    f"{sample}: no {needed}: give a folder as `hydronav simulate` writes one"
                )
    with atomic_output_dir(out, overwrite=is_earlier_demo(out)) as staging:
        if sample is None:
            sample = staging / "simulated"
            if progress is not None:
                progress.stage("simulate", total=None)
            write_mission(
                sample, SCENARIO, seed=SEED, duration_s=duration_s, dvl_message=DVL_MESSAGE
            )
        return compare_mission(
            [sample / "mission"],
            sample / "config.toml",
            staging / "compare",
            runs=runs,
            progress=progress,
            command=command,
            jobs=jobs,
        )
