"""Turn gtsam solver failures into an EstimationError that says what is unobservable.

gtsam raises a ``RuntimeError`` ("Indeterminate linear system detected while
working near variable ... (Symbol: v12)") when the graph leaves some
direction unconstrained. The message names the variable; this module maps the
symbol back to the quantity and the keyframe time and says what usually
constrains it.
"""

from __future__ import annotations

import re

import gtsam
import numpy as np
from numpy.typing import NDArray

from smoother.errors import EstimationError

_SYMBOL = re.compile(r"Symbol:\s*([A-Za-z])(\d+)")

_WHAT = {
    "x": ("the pose", "the heading (magnetometer) and depth"),
    "v": ("the velocity", "the DVL or the thruster inputs of the hydrodynamic model"),
    "b": ("the IMU bias", "the IMU samples between keyframes"),
    "c": ("the water current", "the DVL together with the hydrodynamic model"),
    "m": ("the hydrodynamic model scales", "the DVL while the thrusters push"),
    "s": ("the DVL scale factor", "DVL reports while the vehicle moves"),
}


def solver_error(
    err: RuntimeError, keyframes_ns: NDArray[np.int64], source: str
) -> EstimationError:
    """An EstimationError explaining ``err`` (the original message if it is not recognised)."""
    text = str(err)
    match = _SYMBOL.search(text)
    indeterminate = "ndeterminant" in text or "ndeterminate" in text
    if not indeterminate or match is None:
        first = text.strip().splitlines()[0] if text.strip() else type(err).__name__
        return EstimationError(f"{source}: the graph optimisation failed: {first}")
    letter, index = match.group(1).lower(), int(match.group(2))
    quantity, remedy = _WHAT.get(letter, (f"variable {match.group(0)}", "more measurements"))
    where = ""
    if letter in "xvbc" and 0 <= index < len(keyframes_ns):
        seconds = float(keyframes_ns[index] - keyframes_ns[0]) * 1e-9
        where = f" at keyframe {index} ({seconds:.2f} s from the start)"
    symbol = gtsam.Symbol(letter, index).string()
    return EstimationError(
        f"{source}: {quantity}{where} ({symbol}) is unobservable with the data and options "
        f"given: it needs {remedy}"
    )
