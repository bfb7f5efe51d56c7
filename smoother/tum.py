"""TUM trajectory files: ``t x y z qx qy qz qw`` per line.

hydronav's convention for every ``*.tum`` it writes: ``t`` is the bag header
stamp time in seconds (float, 9 decimals), ``x y z`` is ``p_n`` (NED, m) of
the body origin, and ``qx qy qz qw`` is ``q_nb_xyzw`` (body to NED). Lines
starting with ``#`` are comments.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from smoother.errors import HydronavError
from smoother.output import write_text_atomic
from smoother.rotations import wxyz_to_xyzw, xyzw_to_wxyz


@dataclass(frozen=True)
class TumTrajectory:
    """A trajectory as stored in a TUM file."""

    t_ns: NDArray[np.int64]
    p_n: NDArray[np.float64]
    q_nb_wxyz: NDArray[np.float64]


def format_tum(
    t_ns: NDArray[np.int64],
    p_n: NDArray[np.float64],
    q_nb_wxyz: NDArray[np.float64],
    *,
    header: bool = True,
) -> str:
    """TUM text for stamps (ns), NED positions (N, 3) and quaternions wxyz (N, 4).

    ``header=False`` leaves out the comment line (for appending chunks to a file).
    """
    q_xyzw = wxyz_to_xyzw(np.asarray(q_nb_wxyz))
    seconds = np.asarray(t_ns, dtype=np.int64)
    lines = (
        ["# t x y z qx qy qz qw  (t: header stamp, s; p_n: NED, m; q_nb_xyzw: body to NED)"]
        if header
        else []
    )
    for t, p, q in zip(seconds.tolist(), np.asarray(p_n).tolist(), q_xyzw.tolist(), strict=True):
        lines.append(
            f"{t // 1_000_000_000}.{t % 1_000_000_000:09d} "
            + " ".join(f"{v:.6f}" for v in p)
            + " "
            + " ".join(f"{v:.9f}" for v in q)
        )
    return "\n".join(lines) + "\n"


def write_tum(
    path: Path,
    t_ns: NDArray[np.int64],
    p_n: NDArray[np.float64],
    q_nb_wxyz: NDArray[np.float64],
) -> None:
    """Write a TUM file atomically (see the module docstring for the conventions)."""
    write_text_atomic(Path(path), format_tum(t_ns, p_n, q_nb_wxyz))


def read_tum(path: Path) -> TumTrajectory:
    """Read a TUM file written by hydronav or any tool using the same columns."""
    path = Path(path)
    stamps: list[int] = []
    rows: list[list[float]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise HydronavError(f"cannot read trajectory {path}: {err.strerror}") from err
    for number, raw_line in enumerate(text.splitlines(), start=1):
        line = raw_line.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        if len(fields) != 8:
            raise HydronavError(
                f"{path}:{number}: a TUM line has 8 columns 't x y z qx qy qz qw', "
                f"found {len(fields)}"
            )
        whole, _, frac = fields[0].partition(".")
        try:
            stamps.append(int(whole) * 1_000_000_000 + int((frac + "000000000")[:9] or 0))
            rows.append([float(v) for v in fields[1:]])
        except ValueError as err:
            raise HydronavError(f"{path}:{number}: not a number in a TUM line") from err
    if not rows:
        raise HydronavError(f"{path} holds no trajectory lines")
    values = np.asarray(rows)
    return TumTrajectory(
        t_ns=np.asarray(stamps, dtype=np.int64),
        p_n=values[:, :3],
        q_nb_wxyz=xyzw_to_wxyz(values[:, 3:]),
    )
