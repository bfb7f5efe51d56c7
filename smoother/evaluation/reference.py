"""References to evaluate estimates against: a timed trajectory or an untimed surveyed path.

- :class:`TimedReference`: a trajectory with stamps (a TUM file, or the
  simulator's ``truth.csv``), interpolated at the estimate's stamps (linear in
  position, velocity and current, slerp in attitude), only where the two overlap.
  For a ``truth.tum`` with the simulator's ``truth.csv`` beside it, the CSV is
  read instead: the same trajectory plus the true velocity ``v_n`` and water
  current ``c_n``. A TUM file alone gives velocities by central differences
  of its positions.
- :class:`SurveyedPath`: points ``north,east[,down]`` (m, local NED, the
  estimate's origin) along a path the vehicle followed without times (the
  paper's cable on the lake bottom); evaluated as distances to the polyline.
"""

from __future__ import annotations

import csv
import dataclasses
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from smoother import quaternions
from smoother.errors import HydronavError
from smoother.tum import read_tum

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

TRUTH_TUM = "truth.tum"
TRUTH_CSV = "truth.csv"


@dataclass(frozen=True)
class ReferenceSamples:
    """A timed reference at query stamps inside its time span.

    ``inside`` (Q,) marks the query stamps within the reference's span; the
    arrays hold the reference at those stamps only (M = ``inside.sum()``):
    ``p_n`` (M, 3) m NED, ``q_nb_wxyz`` (M, 4), ``v_n`` (M, 3) m/s NED,
    ``c_n`` (M, 3) m/s NED or ``None`` where the reference has no current.
    """

    inside: BoolArray
    t_ns: Int64Array
    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    c_n: FloatArray | None


class TruthLike(Protocol):
    """What a simulated truth offers (e.g. :class:`smoother.simulate.Truth`)."""

    @property
    def t_ns(self) -> Int64Array: ...
    @property
    def p_n(self) -> FloatArray: ...
    @property
    def q_nb_wxyz(self) -> FloatArray: ...
    @property
    def v_n(self) -> FloatArray: ...
    @property
    def c_n(self) -> FloatArray: ...


@dataclass(frozen=True)
class TimedReference:
    """A reference trajectory: stamps (ns), ``p_n`` (N, 3) m, ``q_nb_wxyz`` (N, 4).

    ``v_n`` (N, 3) m/s NED is the reference's own velocity when it has one
    (``velocity_measured``), else central differences of ``p_n``. ``c_n``
    (N, 3) m/s NED is the true water current when known. ``description``
    says where it came from, for reports.
    """

    t_ns: Int64Array
    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    velocity_measured: bool
    c_n: FloatArray | None
    description: str

    def __post_init__(self) -> None:
        if self.t_ns.shape[0] < 2 or np.any(np.diff(self.t_ns) <= 0):
            raise HydronavError(
                f"reference {self.description}: needs at least two samples with strictly "
                "increasing stamps"
            )

    @classmethod
    def from_truth(cls, truth: TruthLike, description: str = "simulated truth") -> TimedReference:
        """The reference of an in-memory simulation (``run_scenario(...).truth``)."""
        return cls(
            t_ns=np.asarray(truth.t_ns, dtype=np.int64),
            p_n=np.asarray(truth.p_n, dtype=float),
            q_nb_wxyz=quaternions.normalize(np.asarray(truth.q_nb_wxyz, dtype=float)),
            v_n=np.asarray(truth.v_n, dtype=float),
            velocity_measured=True,
            c_n=np.asarray(truth.c_n, dtype=float),
            description=description,
        )

    def sample(self, t_ns: Int64Array) -> ReferenceSamples:
        """The reference at stamps ``t_ns`` inside its span (linear, slerp for attitude)."""
        t_query = np.asarray(t_ns, dtype=np.int64)
        inside = (t_query >= self.t_ns[0]) & (t_query <= self.t_ns[-1])
        t_in = t_query[inside]
        k = np.clip(np.searchsorted(self.t_ns, t_in, side="right") - 1, 0, self.t_ns.shape[0] - 2)
        t0 = self.t_ns[k]
        alpha = (t_in - t0).astype(np.float64) / (self.t_ns[k + 1] - t0).astype(np.float64)

        def lerp(values: FloatArray) -> FloatArray:
            result: FloatArray = values[k] + alpha[:, None] * (values[k + 1] - values[k])
            return result

        return ReferenceSamples(
            inside=inside,
            t_ns=t_in,
            p_n=lerp(self.p_n),
            q_nb_wxyz=quaternions.slerp(self.q_nb_wxyz[k], self.q_nb_wxyz[k + 1], alpha),
            v_n=lerp(self.v_n),
            c_n=None if self.c_n is None else lerp(self.c_n),
        )


@dataclass(frozen=True)
class SurveyedPath:
    """An untimed path: vertices ``points_n`` (M, 2) north, east or (M, 3) with down, m."""

    points_n: FloatArray
    description: str

    def __post_init__(self) -> None:
        if self.points_n.ndim != 2 or self.points_n.shape[1] not in (2, 3):
            raise HydronavError(
                f"surveyed path {self.description}: rows must be north,east or north,east,down"
            )
        if self.points_n.shape[0] < 2:
            raise HydronavError(f"surveyed path {self.description}: needs at least two points")

    @property
    def has_down(self) -> bool:
        """Whether the path gives depths (then distances are 3-D, else horizontal)."""
        return bool(self.points_n.shape[1] == 3)


Reference = TimedReference | SurveyedPath


def load_reference(path: Path) -> Reference:
    """Read a reference file: ``*.tum`` (timed), a CSV with a ``t_ns`` column
    (timed: the simulator's ``truth.csv`` or an estimate's ``trajectory.csv``) or a
    CSV of ``north,east[,down]`` points.
    """
    path = Path(path)
    if not path.is_file():
        raise HydronavError(f"reference {path}: no such file: check --reference")
    if path.suffix.lower() == ".tum":
        return _timed_from_tum(path)
    if path.suffix.lower() == ".csv":
        names, rows = _read_csv(path)
        if names is not None and "t_ns" in names:
            return _timed_from_csv(path, names, rows)
        return SurveyedPath(points_n=_path_points(path, names, rows), description=str(path))
    raise HydronavError(
        f"reference {path}: unknown kind: give a .tum trajectory, the simulator's truth.csv "
        "or a .csv of north,east[,down] points"
    )


def find_truth_beside(bag_paths: Sequence[Path]) -> Path | None:
    """The simulator's ``truth.tum`` next to the first bag (or inside a bag folder), if any."""
    if not bag_paths:
        return None
    bag = Path(bag_paths[0])
    for folder in (bag, bag.parent) if bag.is_dir() else (bag.parent,):
        candidate = folder / TRUTH_TUM
        if candidate.is_file():
            return candidate
    return None


def resolve_reference(
    reference_path: Path | None, bag_paths: Sequence[Path]
) -> tuple[Reference | None, str | None]:
    """The reference to evaluate against, and a sentence saying which one and why.

    An explicit ``reference_path`` wins; otherwise the simulator's ``truth.tum``
    beside the bag, if there is one; otherwise ``(None, None)``.
    """
    if reference_path is not None:
        reference = load_reference(reference_path)
        return reference, f"{reference.description}, given with --reference"
    truth = find_truth_beside(bag_paths)
    if truth is None:
        return None, None
    reference = load_reference(truth)
    return reference, f"simulator truth found beside the bag: {reference.description}"


def _timed_from_tum(path: Path) -> TimedReference:
    companion = path.with_suffix(".csv")
    if companion.is_file():
        names, rows = _read_csv(companion)
        if names is not None and "t_ns" in names:
            truth = _timed_from_csv(companion, names, rows)
            return dataclasses.replace(
                truth, description=f"{path} (with velocity and current from {companion.name})"
            )
    tum = read_tum(path)
    if tum.t_ns.shape[0] < 2:
        raise HydronavError(f"reference {path}: a trajectory needs at least two samples")
    return TimedReference(
        t_ns=tum.t_ns,
        p_n=tum.p_n,
        q_nb_wxyz=quaternions.normalize(tum.q_nb_wxyz),
        v_n=_central_velocity(tum.t_ns, tum.p_n),
        velocity_measured=False,
        c_n=None,
        description=str(path),
    )


def _central_velocity(t_ns: Int64Array, p_n: FloatArray) -> FloatArray:
    """``v_n`` by central differences of positions (one-sided at the ends), m/s."""
    t_s = (t_ns - t_ns[0]).astype(np.float64) * 1e-9
    result: FloatArray = np.gradient(p_n, t_s, axis=0)
    return result


_UNIT_SUFFIX = re.compile(r"\s*[\[(].*[\])]\s*$")


def _read_csv(path: Path) -> tuple[list[str] | None, FloatArray]:
    """A numeric CSV: the header names (unit suffixes such as ``[m]`` removed), or
    ``None`` when the first row is numeric, and the values. ``#`` lines are comments."""
    try:
        with path.open(encoding="utf-8", newline="") as handle:
            lines = [line for line in handle if line.strip() and not line.lstrip().startswith("#")]
    except OSError as err:
        raise HydronavError(f"reference {path}: cannot read: {err.strerror}") from err
    table = list(csv.reader(lines))
    if not table:
        raise HydronavError(f"reference {path}: holds no rows")
    names: list[str] | None = None
    if not _is_numeric_row(table[0]):
        names = [_UNIT_SUFFIX.sub("", cell.strip()) for cell in table[0]]
        table = table[1:]
    try:
        values = np.array([[float(cell) for cell in row] for row in table], dtype=np.float64)
    except ValueError as err:
        raise HydronavError(f"reference {path}: a row holds something other than numbers") from err
    if values.ndim != 2 or values.shape[0] == 0:
        raise HydronavError(f"reference {path}: rows must all have the same number of columns")
    return names, values


def _is_numeric_row(row: list[str]) -> bool:
    try:
        [float(cell) for cell in row]
    except ValueError:
        return False
    return True


def _columns(path: Path, names: list[str], rows: FloatArray, prefix: str, n: int) -> FloatArray:
    """The ``n`` columns whose names start with ``prefix`` followed by a separator."""
    pattern = re.compile(rf"^{re.escape(prefix)}([_.\[]|$)")
    index = [i for i, name in enumerate(names) if pattern.match(name)]
    if len(index) != n:
        raise HydronavError(f"reference {path}: expected {n} columns named {prefix}*")
    result: FloatArray = rows[:, index]
    return result


def _has_columns(names: list[str], prefix: str) -> bool:
    pattern = re.compile(rf"^{re.escape(prefix)}([_.\[]|$)")
    return any(pattern.match(name) for name in names)


def _timed_from_csv(path: Path, names: list[str], rows: FloatArray) -> TimedReference:
    """A timed CSV: ``t_ns``, ``p_n_*`` (3), ``q_nb_*`` (4, w x y z), optional ``v_n_*``
    and ``c_n_*`` (3 each); the simulator's truth.csv and hydronav's trajectory.csv are such."""
    t_ns = np.asarray(np.rint(rows[:, names.index("t_ns")]), dtype=np.int64)
    p_n = _columns(path, names, rows, "p_n", 3)
    if any("xyzw" in name for name in names):
        raise HydronavError(f"reference {path}: give the quaternion scalar first (q_nb_wxyz)")
    q_nb_wxyz = quaternions.normalize(_columns(path, names, rows, "q_nb", 4))
    measured = _has_columns(names, "v_n")
    v_n = _columns(path, names, rows, "v_n", 3) if measured else _central_velocity(t_ns, p_n)
    c_n = _columns(path, names, rows, "c_n", 3) if _has_columns(names, "c_n") else None
    return TimedReference(
        t_ns=t_ns,
        p_n=p_n,
        q_nb_wxyz=q_nb_wxyz,
        v_n=v_n,
        velocity_measured=measured,
        c_n=c_n,
        description=str(path),
    )


def _path_points(path: Path, names: list[str] | None, rows: FloatArray) -> FloatArray:
    if names is None:
        if rows.shape[1] not in (2, 3):
            raise HydronavError(
                f"reference {path}: a surveyed path has 2 or 3 columns north,east[,down], "
                f"found {rows.shape[1]}"
            )
        return rows
    lowered = [name.lower() for name in names]
    if lowered[:2] != ["north", "east"] or len(lowered) > 3 or lowered[2:] not in ([], ["down"]):
        raise HydronavError(
            f"reference {path}: a surveyed path's header is north,east[,down] (m, NED), "
            f"found {','.join(names)}"
        )
    return rows
