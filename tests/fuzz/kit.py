"""Byte mutants of bags and the verdict on one ``hydronav`` run over a hostile input.

A mutant is a copy of a bag whose data file (the ``.bag``, or the ``.db3`` /
``.mcap`` of a ROS 2 folder) was damaged the way disks, interrupted recorders
and bad copies damage files (:class:`Mutation`): bytes flipped, a span
overwritten with random bytes or with ``0xff`` (which turns record lengths and
stamps into huge values), the file cut short, a chunk of it duplicated.

:func:`run_cli` runs one command in-process through click's ``CliRunner``
under a wall-clock bound (``SIGALRM``, which interrupts Python code between
numba kernels) and :func:`verdict` says whether the run behaved: exit status 0
with finite results and the repairs reported, or exit status 1 with one line
on stderr. Anything else (a traceback, a second line, a time-out, NaN in a
result, unreported repairs) is a failure, named in the verdict.
"""

from __future__ import annotations

import json
import math
import shutil
import signal
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from click.testing import CliRunner

from smoother.cli import main

#: Seconds a run may take per MB of bag, plus a floor (the EKF's compile is done beforehand).
SECONDS_PER_MB = 20.0
SECONDS_FLOOR = 30.0


class Kind(StrEnum):
    """How a mutant's data file is damaged."""

    FLIP = "flip"  # a few bytes XOR-ed with random values
    OVERWRITE = "overwrite"  # a span replaced by random bytes
    SATURATE = "saturate"  # a span of 0xff: huge lengths, counts and stamps
    TRUNCATE = "truncate"  # the file cut short
    DUPLICATE = "duplicate"  # a span copied and inserted elsewhere


@dataclass(frozen=True)
class Mutation:
    """One damage: ``kind``, where (byte ``offset``), how much (``size`` bytes), ``seed``."""

    kind: Kind
    offset: int
    size: int
    seed: int

    def apply(self, data: bytes) -> bytes:
        """``data`` damaged by this mutation (a new bytes object)."""
        rng = np.random.default_rng(self.seed)
        end = min(len(data), self.offset + self.size)
        if self.kind is Kind.TRUNCATE:
            return data[: self.offset]
        if self.kind is Kind.DUPLICATE:
            target = int(rng.integers(0, len(data) + 1))
            return data[:target] + data[self.offset : end] + data[target:]
        out = bytearray(data)
        if self.kind is Kind.FLIP:
            at = rng.integers(self.offset, max(self.offset + 1, end), size=min(8, self.size))
            for k in at.tolist():
                out[k] ^= int(rng.integers(1, 256))
        elif self.kind is Kind.OVERWRITE:
            out[self.offset : end] = rng.integers(0, 256, end - self.offset, np.uint8).tobytes()
        else:
            out[self.offset : end] = b"\xff" * (end - self.offset)
        return bytes(out)

    def label(self) -> str:
        """``kind@offset+size`` for tables and failure messages."""
        return f"{self.kind.value}@{self.offset}+{self.size}"


def mutations(length: int, count: int, seed: int) -> list[Mutation]:
    """``count`` seeded mutations of a file of ``length`` bytes, every kind in turn.

    Offsets favour the file's head and tail (headers, the index, the summary of
    an mcap, the sqlite3 schema) as much as its body.
    """
    rng = np.random.default_rng(seed)
    kinds = list(Kind)
    out = []
    for k in range(count):
        kind = kinds[k % len(kinds)]
        region = int(rng.integers(0, 3))
        edge = min(length, 4096)
        if region == 0:
            offset = int(rng.integers(0, edge))
        elif region == 1:
            offset = int(rng.integers(max(0, length - edge), length))
        else:
            offset = int(rng.integers(0, length))
        size = 1 if kind is Kind.TRUNCATE else int(rng.choice([1, 2, 4, 8, 16, 64, 512]))
        if kind is Kind.TRUNCATE:
            offset = int(rng.integers(1, length)) if region == 2 else max(1, offset)
        out.append(Mutation(kind, offset, size, int(rng.integers(0, 2**31))))
    return out


def data_file(bag: Path) -> Path:
    """The file holding a bag's records: a ``.bag`` itself, or a ROS 2 folder's storage file."""
    if bag.is_file():
        return bag
    return next(p for p in sorted(bag.iterdir()) if p.suffix in (".db3", ".mcap"))


def write_mutant(bag: Path, mutation: Mutation, target: Path) -> Path:
    """A copy of ``bag`` at ``target`` with ``mutation`` applied to its data file."""
    if bag.is_file():
        target.write_bytes(mutation.apply(bag.read_bytes()))
        return target
    shutil.copytree(bag, target)
    storage = data_file(target)
    storage.write_bytes(mutation.apply(storage.read_bytes()))
    return target


class Status(StrEnum):
    """How a run ended."""

    OK = "ok"  # exit 0, finite results, repairs reported
    ERROR = "error"  # exit 1, one line on stderr
    FAILURE = "failure"  # anything else: a bug


@dataclass(frozen=True)
class Outcome:
    """The verdict on one run: its status, why (for failures) and how long it took (s)."""

    status: Status
    detail: str
    seconds: float


class RunTimeout(BaseException):
    """Raised by the alarm when a run exceeds its time bound (not caught by the CLI)."""


@contextmanager
def time_bound(seconds: float) -> Iterator[None]:
    """Raise :class:`RunTimeout` in the block after ``seconds`` of wall-clock time."""

    def expire(signum: int, frame: FrameType | None) -> None:
        raise RunTimeout(f"still running after {seconds:.0f} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def bound_for(bag: Path) -> float:
    """The time bound of a run over ``bag``, s: proportional to its size, with a floor."""
    size = sum(p.stat().st_size for p in ([bag] if bag.is_file() else bag.iterdir()))
    return SECONDS_FLOOR + SECONDS_PER_MB * size / 1e6


@dataclass(frozen=True)
class Run:
    """What one in-process CLI run gave: exit code, streams, exception, seconds."""

    exit_code: int
    stdout: str
    stderr: str
    exception: BaseException | None
    seconds: float


def run_cli(args: Sequence[str], *, bound_s: float) -> Run:
    """``hydronav ARGS`` in-process, stopped after ``bound_s`` seconds; numpy's
    RuntimeWarnings (every one, not only the first per place) are added to stderr."""
    runner = CliRunner()
    started = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        try:
            with time_bound(bound_s):
                result = runner.invoke(main, list(args), catch_exceptions=True)
        except RunTimeout as err:
            return Run(-1, "", "", err, time.perf_counter() - started)
    exception = result.exception if not isinstance(result.exception, SystemExit) else None
    shown = [f"{w.category.__name__}: {w.message}" for w in caught if w.category is RuntimeWarning]
    stderr = "\n".join([*shown, result.stderr]) if shown else result.stderr
    return Run(result.exit_code, result.stdout, stderr, exception, time.perf_counter() - started)


def verdict(run: Run, *, output: Path | None = None) -> Outcome:
    """Judge ``run``: see the module doc. ``output``: the folder a reconstruct wrote."""

    def failure(detail: str) -> Outcome:
        return Outcome(Status.FAILURE, detail, run.seconds)

    if run.exception is not None:
        return failure(f"{type(run.exception).__name__}: {_one_line(str(run.exception))}")
    if "Traceback" in run.stderr or "Warning" in run.stderr:
        return failure(f"stderr: {_one_line(run.stderr)}")
    if run.exit_code == 1:
        lines = run.stderr.strip().splitlines()
        if len(lines) != 1 or not lines[0].startswith("hydronav: error: "):
            return failure(f"exit 1 with stderr {run.stderr!r}")
        return Outcome(Status.ERROR, lines[0], run.seconds)
    if run.exit_code != 0:
        return failure(f"exit {run.exit_code}: {_one_line(run.stderr)}")
    problem = _result_problem(run, output)
    if problem:
        return failure(problem)
    return Outcome(Status.OK, "", run.seconds)


def _one_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1][:300] if lines else ""


def _result_problem(run: Run, output: Path | None) -> str | None:
    """Why a successful run's result is wrong (non-finite, repairs unreported), or None."""
    if output is None:  # inspect --json
        try:
            document = json.loads(run.stdout)
        except json.JSONDecodeError as err:
            return f"inspect --json printed no JSON: {err}"
        return None if "validation" in document else "inspect --json has no validation"
    summary_path = output / "summary.json"
    if not summary_path.exists():
        return "exit 0 without summary.json"
    summary = json.loads(summary_path.read_text())
    for key in ("duration_s", "distance_m", "final_position_sigma_m"):
        value = summary.get(key)
        if not isinstance(value, int | float) or not math.isfinite(value):
            return f"summary.json {key} = {value!r}"
    if "repairs" not in summary:
        return "summary.json does not list the data repairs"
    if summary["repairs"] and "data repairs:" not in run.stderr:
        return "repairs listed in summary.json but not on stderr"
    trajectory = np.loadtxt(output / "trajectory.tum", ndmin=2)
    if trajectory.shape[0] < 2 or not np.all(np.isfinite(trajectory)):
        return f"trajectory.tum has {trajectory.shape[0]} rows or non-finite values"
    return None


def tally(outcomes: Sequence[Outcome]) -> dict[str, Any]:
    """Counts per status and the failures' details."""
    counts = {s.value: sum(o.status is s for o in outcomes) for s in Status}
    return {**counts, "failures": [o.detail for o in outcomes if o.status is Status.FAILURE]}
