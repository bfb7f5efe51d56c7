"""The files beside a simulated bag: truth trajectory and scenario record.

- ``truth.tum``: ``t x y z qx qy qz qw`` (:mod:`smoother.tum` conventions:
  header-stamp seconds, ``p_n`` NED metres, ``q_nb_xyzw``).
- ``truth.csv``: one row per truth sample (every ``truth_every``-th grid
  point) with the columns of :data:`truth_csv_columns`, a header row naming
  each column with its unit.
- ``config.toml`` (written by :func:`smoother.config.writing.config_text`):
  the navigation configuration (vehicle and sensors as configured, without the
  truth mismatch, plus ``[topics]``), loadable by
  :func:`smoother.config.loader.load_config` as is, in the words and comments
  of the configuration it was copied from.
- ``scenario.json``: :meth:`MissionRun.info` (scenario, seed, mismatch,
  realised biases and scale errors, DVL outages, current, version).

Both truth files are written chunk by chunk.
"""

from __future__ import annotations

import json
from pathlib import Path
from types import TracebackType
from typing import Any, TextIO

import numpy as np

from smoother.errors import OutputError
from smoother.simulate.truth import Truth
from smoother.tum import format_tum

_AXES_N = ("north", "east", "down")
_AXES_B = ("x", "y", "z")


def truth_csv_columns(thruster_names: tuple[str, ...]) -> list[str]:
    """Column names (with units) of truth.csv."""
    columns = ["t_ns"]
    columns += [f"p_n_{a}_m" for a in _AXES_N]
    columns += [f"q_nb_{a}" for a in ("w", "x", "y", "z")]
    columns += [f"v_n_{a}_m_s" for a in _AXES_N]
    columns += [f"v_b_{a}_m_s" for a in _AXES_B]
    columns += [f"omega_b_{a}_rad_s" for a in _AXES_B]
    columns += [f"c_n_{a}_m_s" for a in _AXES_N]
    columns += [f"force_{name}_N" for name in thruster_names]
    return columns


_ROW_FORMATS = ("%.6f",) * 3 + ("%.9f",) * 4 + ("%.6f",) * 12


class TruthWriter:
    """Writes truth.tum and truth.csv into a folder, chunk by chunk (a context manager)."""

    def __init__(self, folder: Path, thruster_names: tuple[str, ...]) -> None:
        self._folder = folder
        self._names = thruster_names
        self._row_format = ",".join(_ROW_FORMATS + ("%.4f",) * len(thruster_names))
        self._tum: TextIO | None = None
        self._csv: TextIO | None = None
        self._first = True

    def __enter__(self) -> TruthWriter:
        try:
            self._tum = (self._folder / "truth.tum").open("w", encoding="utf-8")
            self._csv = (self._folder / "truth.csv").open("w", encoding="utf-8")
        except OSError as err:
            raise OutputError(f"cannot write truth files in {self._folder}: {err}") from err
        self._csv.write(",".join(truth_csv_columns(self._names)) + "\n")
        return self

    def write(self, truth: Truth) -> None:
        """Append rows (already decimated and without repeated boundary rows)."""
        if self._tum is None or self._csv is None:
            raise OutputError("truth files are not open: use TruthWriter as a context manager")
        if len(truth) == 0:
            return
        text = format_tum(truth.t_ns, truth.p_n, truth.q_nb_wxyz, header=self._first)
        self._first = False
        self._tum.write(text)
        values = np.hstack(
            [
                truth.p_n,
                truth.q_nb_wxyz,
                truth.v_n,
                truth.v_b,
                truth.omega_b,
                truth.c_n,
                truth.thruster_forces,
            ]
        )
        fmt = self._row_format
        self._csv.write(
            "".join(
                f"{t}," + fmt % tuple(row) + "\n"
                for t, row in zip(truth.t_ns.tolist(), values.tolist(), strict=True)
            )
        )

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        for handle in (self._tum, self._csv):
            if handle is not None:
                handle.close()


def scenario_json(info: dict[str, Any]) -> str:
    """JSON text of a scenario record."""
    return json.dumps(info, indent=2, sort_keys=False) + "\n"
