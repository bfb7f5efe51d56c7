"""Water-current factors (built-in ``BetweenFactorPoint3`` / ``PriorFactorPoint3``).

The current ``c_n`` (NED velocity of the water over ground, m/s) is one
``Point3`` per keyframe. Between keyframes it follows a random walk::

    c_j - c_i ~ N(0, diag(q_h^2, q_h^2, q_v^2) dt)

with densities ``q_h`` (north, east) and ``q_v`` (down) in m/s/sqrt(s). The
current is horizontal by default: ``q_v`` and the prior's vertical sigma are
small, pinning the vertical component near zero. The zero-mean prior keeps the
current well-posed when nothing else observes it (no DVL: only the
through-water speed factors see ``v_n - c_n``); add it once per chain of
current variables (the first keyframe, and again after any break in the chain).
"""

from __future__ import annotations

import math

import gtsam
import numpy as np

from factors._linalg import positive


def current_random_walk_factor(
    key_i: int,
    key_j: int,
    dt: float,
    *,
    q_horizontal: float,
    q_vertical: float = 1e-5,
) -> gtsam.BetweenFactorPoint3:
    """Random walk of the current from ``key_i`` to ``key_j`` over ``dt`` seconds.

    Sigmas ``q sqrt(dt)`` (m/s) per axis; ``q_horizontal``, ``q_vertical`` in m/s/sqrt(s).
    """
    root_dt = math.sqrt(positive(dt, "current random-walk dt"))
    sigmas = np.array(
        [
            positive(q_horizontal, "q_horizontal") * root_dt,
            positive(q_horizontal, "q_horizontal") * root_dt,
            positive(q_vertical, "q_vertical") * root_dt,
        ]
    )
    return gtsam.BetweenFactorPoint3(
        key_i, key_j, np.zeros(3), gtsam.noiseModel.Diagonal.Sigmas(sigmas)
    )


def current_prior_factor(
    key: int, *, sigma_horizontal: float = 0.5, sigma_vertical: float = 1e-3
) -> gtsam.PriorFactorPoint3:
    """Zero-mean prior on the current at ``key``; sigmas in m/s (north, east; down)."""
    sigmas = np.array(
        [
            positive(sigma_horizontal, "sigma_horizontal"),
            positive(sigma_horizontal, "sigma_horizontal"),
            positive(sigma_vertical, "sigma_vertical"),
        ]
    )
    return gtsam.PriorFactorPoint3(key, np.zeros(3), gtsam.noiseModel.Diagonal.Sigmas(sigmas))
