"""Marginal covariances of the smoothed keyframes, from the full graph at the solution.

Two-filter form. The graph linearised at the solution (the last linearisation
of :mod:`smoother.graph.batch`) is cut after each keyframe ``k``: *past*
factors are those whose latest keyframe is at most ``k``, *future* factors
the rest. Past and future are independent given the variables they share
(``S_k``: keyframe ``k``, the start of a model span still open, the
mission-wide variables), so the joint information of ``S_k`` is the sum of

- the forward marginal: the past factors with every other variable
  eliminated, built keyframe by keyframe (an information filter), and
- the backward marginal: the same from the future factors, built from the
  last keyframe back,

and the marginal covariance of keyframe ``k`` is a block of its inverse. Both
filters are kept in square-root form (a small upper-triangular ``R`` over
the frontier variables, updated by QR), so nothing is squared, and each
covariance comes from the information on the small set ``S_k``: no recursion
carries round-off from keyframe to keyframe. (The Rauch-Tung-Striebel /
Takahashi recursion on the Bayes net, and gtsam's Bayes-tree shortcuts,
amplify round-off by the backward gain at every keyframe where the velocity
is unobserved: a 60 s DVL outage made their covariances wrong by orders of
magnitude.) Time and memory are linear in the mission length.

Frames of what is returned:

- ``cov_p_n`` (K, 3, 3), m^2, NED: the Pose3 tangent's translation block is a
  body-frame offset (``p_n + R_nb dp_b``), rotated as ``R_nb S_pp R_nb^T``;
- ``cov_theta_b`` (K, 3, 3), rad^2: the Pose3 rotation block, a body-frame
  rotation vector (``R_nb Exp(dtheta_b)``);
- ``cov_v_n``, ``cov_c_n`` (K, 3, 3): NED vectors, (m/s)^2;
- ``globals``: each mission-wide variable's covariance.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

import gtsam
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from factors.keys import KeyframeKeys, keyframe_index, variable_dimension

FloatArray = NDArray[np.float64]

#: ``arange(d)`` for each variable dimension d (column offsets are added to it).
_RANGES = {d: np.arange(d, dtype=np.int64) for d in range(1, 7)}


@dataclass(frozen=True)
class KeyframeMarginals:
    """Per-keyframe covariances (module docstring) and the time they took (s)."""

    cov_p_n: FloatArray
    cov_theta_b: FloatArray
    cov_v_n: FloatArray
    cov_c_n: FloatArray
    globals: dict[int, FloatArray]
    seconds: float


@dataclass(frozen=True)
class _Rows:
    """One linear factor: whitened Jacobian rows over its keys, and its keyframe span."""

    keys: tuple[int, ...]
    A: FloatArray
    first: int
    last: int


class _SqrtInformation:
    """Information ``R^T R`` over an ordered set of variables, ``R`` upper triangular."""

    def __init__(self, dims: dict[int, int]) -> None:
        self._dims = dims
        self.keys: list[int] = []
        self.R = np.zeros((0, 0))
        self._offsets: dict[int, int] = {}

    def _layout(self) -> None:
        self._offsets = {}
        start = 0
        for key in self.keys:
            self._offsets[key] = start
            start += self._dims[key]

    def columns(self, keys: Iterable[int]) -> NDArray[np.int64]:
        """Column indices of ``keys`` (in that order) in ``R``."""
        parts = [_RANGES[self._dims[k]] + self._offsets[k] for k in keys]
        if not parts:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate(parts)

    def update(self, factors: list[_Rows], eliminate: set[int]) -> None:
        """Add ``factors``, then marginalise the variables ``eliminate`` out."""
        for factor in factors:
            for key in factor.keys:
                if key not in self._offsets:
                    self._offsets[key] = -1
                    self.keys.append(key)
        old_width = self.R.shape[1]
        self._layout()
        width = sum(self._dims[k] for k in self.keys)
        height = self.R.shape[0] + sum(f.A.shape[0] for f in factors)
        stacked = np.zeros((height, width))
        stacked[: self.R.shape[0], :old_width] = self.R
        row = self.R.shape[0]
        for factor in factors:
            count = factor.A.shape[0]
            stacked[row : row + count, self.columns(factor.keys)] = factor.A
            row += count
        gone = [k for k in self.keys if k in eliminate]
        kept = [k for k in self.keys if k not in eliminate]
        order = np.concatenate([self.columns(gone), self.columns(kept)])
        R = _qr_r(stacked[:, order])
        cut = int(sum(self._dims[k] for k in gone))
        self.R = _square(R[cut:, cut:], width - cut)
        self.keys = kept
        self._layout()

    def embedded(self, keys: list[int], layout: _SqrtInformation) -> FloatArray:
        """``R`` with its columns placed in ``layout`` (whose keys include these)."""
        width = sum(self._dims[k] for k in keys)
        out = np.zeros((self.R.shape[0], width))
        if self.keys:
            out[:, layout.columns(self.keys)] = self.R
        return out

    def copy(self) -> _SqrtInformation:
        """An independent copy."""
        other = _SqrtInformation(self._dims)
        other.keys = list(self.keys)
        other.R = self.R.copy()
        other._layout()
        return other


def _qr_r(matrix: FloatArray) -> FloatArray:
    """The R factor of a QR decomposition (LAPACK, no finiteness check)."""
    result: FloatArray = scipy.linalg.qr(matrix, mode="r", overwrite_a=True, check_finite=False)[0]
    return result


def _square(R: FloatArray, width: int) -> FloatArray:
    """Pad or trim the rows of a QR factor to ``width`` (a short stack has fewer rows)."""
    if R.shape[0] >= width:
        return R[:width]
    return np.vstack([R, np.zeros((width - R.shape[0], R.shape[1]))])


def _factor_rows(linear: gtsam.GaussianFactorGraph, dims: dict[int, int]) -> list[_Rows]:
    out = []
    for i in range(linear.size()):
        if not linear.exists(i):
            continue
        factor = linear.at(i)
        keys = tuple(factor.keys())
        A, _ = factor.jacobian()
        frames = [frame for frame in map(keyframe_index, keys) if frame is not None]
        first = min(frames) if frames else 0
        last = max(frames) if frames else 0
        out.append(_Rows(keys=keys, A=np.asarray(A, dtype=float), first=first, last=last))
    return out


def _joint_covariance(
    forward: _SqrtInformation, backward: _SqrtInformation, dims: dict[int, int]
) -> tuple[_SqrtInformation, FloatArray]:
    """Covariance of the union of both frontiers (and its column layout)."""
    layout = _SqrtInformation(dims)
    layout.keys = list(dict.fromkeys([*forward.keys, *backward.keys]))
    layout._layout()
    stacked = np.vstack(
        [forward.embedded(layout.keys, layout), backward.embedded(layout.keys, layout)]
    )
    R = _square(_qr_r(stacked), stacked.shape[1])
    R_inv = np.linalg.inv(R)
    return layout, R_inv @ R_inv.T


def keyframe_marginals(
    linear: gtsam.GaussianFactorGraph,
    values: gtsam.Values,
    keyframes: int,
    global_keys: list[int],
) -> KeyframeMarginals:
    """Marginal covariances of every keyframe's pose, velocity and current, and the globals.

    ``linear`` is the graph linearised at ``values``.
    """
    clock = time.perf_counter()
    all_keys = list(values.keys())
    dims = {key: variable_dimension(key) for key in all_keys}
    rows = _factor_rows(linear, dims)
    last_use: dict[int, int] = {}
    first_use: dict[int, int] = {}
    for factor in rows:
        for key in factor.keys:
            last_use[key] = max(last_use.get(key, -1), factor.last)
            first_use[key] = min(first_use.get(key, keyframes), factor.last)
    globals_set = set(global_keys)
    by_last: dict[int, list[_Rows]] = {}
    for factor in rows:
        by_last.setdefault(factor.last, []).append(factor)

    backward_states: list[_SqrtInformation] = []  # filled from the last keyframe back
    backward = _SqrtInformation(dims)
    for k in range(keyframes - 1, -1, -1):
        # the future of the cut after keyframe k: factors whose last keyframe is > k
        future = by_last.get(k + 1, [])
        done = {key for f in future for key in f.keys if first_use[key] > k} - globals_set
        backward.update(future, done)
        backward_states.append(backward.copy())

    cov_p_n = np.empty((keyframes, 3, 3))
    cov_theta_b = np.empty((keyframes, 3, 3))
    cov_v_n = np.empty((keyframes, 3, 3))
    cov_c_n = np.empty((keyframes, 3, 3))
    globals_cov: dict[int, FloatArray] = {}
    forward = _SqrtInformation(dims)
    for k in range(keyframes):
        keys_k = KeyframeKeys.at(k)
        own = {keys_k.pose, keys_k.velocity, keys_k.bias, keys_k.current}
        past = by_last.get(k, [])
        done = {key for key in forward.keys if last_use[key] <= k} - globals_set - own
        done |= {key for f in past for key in f.keys if last_use[key] <= k} - globals_set - own
        forward.update(past, done)
        back = backward_states[keyframes - 1 - k]
        layout, covariance = _joint_covariance(forward, back, dims)

        def block(
            key: int, _layout: _SqrtInformation = layout, _cov: FloatArray = covariance
        ) -> FloatArray:
            index = _layout.columns([key])
            result: FloatArray = _cov[np.ix_(index, index)]
            return result

        pose_cov = block(keys_k.pose)
        R_nb = values.atPose3(keys_k.pose).rotation().matrix()
        cov_theta_b[k] = pose_cov[:3, :3]
        cov_p_n[k] = R_nb @ pose_cov[3:, 3:] @ R_nb.T
        cov_v_n[k] = block(keys_k.velocity)
        cov_c_n[k] = block(keys_k.current)
        if k == keyframes - 1:
            globals_cov = {key: block(key) for key in global_keys}
        # keyframe k's own variables leave the forward frontier once nothing later uses them
        forward.update([], {key for key in own if last_use[key] <= k})
    return KeyframeMarginals(
        cov_p_n=cov_p_n,
        cov_theta_b=cov_theta_b,
        cov_v_n=cov_v_n,
        cov_c_n=cov_c_n,
        globals=globals_cov,
        seconds=time.perf_counter() - clock,
    )
