"""The causal, time-ordered pass: iSAM2 over a sliding window (the as-it-arrived estimate).

Keyframes are added in time order to a ``gtsam.ISAM2``. Every ``lag_s``
seconds the window is closed: the joint marginal of the newest keyframe and
the mission-wide variables (``ISAM2.jointMarginalInformation``, from the Bayes
tree, no relinearisation) starts a new iSAM2 as one joint Gaussian prior at
the current estimate (:mod:`smoother.graph.window_prior`); everything older
is dropped. This is the marginalisation a fixed-lag smoother performs, done
once per window instead of once per keyframe, so the iSAM2 size (and the
``Values`` iSAM2 copies into every Python ``CustomFactor`` callback) is
bounded by one window whatever the mission length: the cost per keyframe is
flat. (Measured first:
``gtsam.IncrementalFixedLagSmoother``, with the globals' timestamps moved to
the newest keyframe at each update, re-eliminated and relinearised the whole
window once globals connect every keyframe, its per-keyframe cost growing
tenfold within 60 s; ``ISAM2.marginalizeLeaves`` of the oldest keyframe fails
once iSAM2's ordering mixes keyframes in one clique.)

Mission-wide variables (DVL scale, model scales) are never marginalised: the
marginal factors carry what every closed window knew about them.

For each new keyframe the IMU is preintegrated at the latest bias estimate and
the new state is predicted from the previous estimate
(``PreintegratedCombinedMeasurements.predict``); bias and current are carried
over. After each update the newest state is the causal estimate. The estimate
of each keyframe when its window closes (smoothed over the rest of the window)
is kept as the initial value of the full smoothing pass, which gets every
factor in one Python-held graph.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import gtsam
import numpy as np
from numpy.typing import NDArray

from factors.keys import KeyframeKeys, copy_value
from smoother.graph.builder import FactorKind, GraphBuilder, TaggedFactor
from smoother.graph.initial import InitialState
from smoother.graph.window_prior import joint_gaussian_prior
from smoother.progress import Progress
from smoother.rotations import R_to_quat_wxyz

FloatArray = NDArray[np.float64]

_S_PER_NS = 1e-9


@dataclass(frozen=True)
class CausalTrajectory:
    """Newest-keyframe estimates right after each update (NED, body to NED, m/s).

    Covariances are iSAM2's marginals of the newest keyframe (frames as in
    :mod:`smoother.graph.marginals`), NaN when not computed.
    """

    p_n: FloatArray
    q_nb_wxyz: FloatArray
    v_n: FloatArray
    c_n: FloatArray
    cov_p_n: FloatArray
    cov_theta_b: FloatArray
    cov_v_n: FloatArray
    cov_c_n: FloatArray


@dataclass(frozen=True)
class FactorIndex:
    """Where the factors of one kind sit in the full graph, and their keyframes."""

    kind: FactorKind
    graph_index: NDArray[np.int64]
    keyframe: NDArray[np.int64]


@dataclass(frozen=True)
class ForwardPass:
    """Everything the causal pass produced.

    ``graph``/``values``: the full graph and the initial values of the full
    pass (Python-held); ``index``: factor bookkeeping per kind;
    ``update_s``: wall time per keyframe (building its factors + the update).
    """

    graph: gtsam.NonlinearFactorGraph
    values: gtsam.Values
    index: dict[FactorKind, FactorIndex]
    causal: CausalTrajectory
    update_s: FloatArray


class _Recorder:
    """Appends tagged factors to the full graph and remembers where each kind went."""

    def __init__(self) -> None:
        self.graph = gtsam.NonlinearFactorGraph()
        self._rows: dict[FactorKind, tuple[list[int], list[int]]] = {}

    def add(self, tagged: list[TaggedFactor], new: gtsam.NonlinearFactorGraph) -> None:
        for item in tagged:
            graph_rows, keyframes = self._rows.setdefault(item.kind, ([], []))
            graph_rows.append(self.graph.size())
            keyframes.append(item.keyframe)
            self.graph.add(item.factor)
            new.add(item.factor)

    def index(self) -> dict[FactorKind, FactorIndex]:
        return {
            kind: FactorIndex(
                kind, np.asarray(rows, dtype=np.int64), np.asarray(frames, dtype=np.int64)
            )
            for kind, (rows, frames) in self._rows.items()
        }


def _isam2_params(threshold: float, skip: int) -> gtsam.ISAM2Params:
    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(threshold)
    params.relinearizeSkip = skip
    params.setFactorization("QR")  # see smoother.graph.batch: gtsam's Cholesky pivot heuristic
    return params


def _keyframe_keys(k: int) -> tuple[int, int, int, int]:
    keys = KeyframeKeys.at(k)
    return keys.pose, keys.velocity, keys.bias, keys.current


class _Window:
    """One iSAM2 window: keyframes ``first..`` plus the globals, started from a marginal."""

    def __init__(self, params: gtsam.ISAM2Params, first: int) -> None:
        self.isam = gtsam.ISAM2(params)
        self.first = first

    def close(
        self, params: gtsam.ISAM2Params, newest: int, global_keys: list[int], kept: gtsam.Values
    ) -> _Window:
        """Marginalise keyframes ``first..newest-1`` into a new window starting at ``newest``.

        Their estimates go into ``kept`` (the start of the full pass).
        """
        estimate = self.isam.calculateEstimate()
        for k in range(self.first, newest):
            for key in _keyframe_keys(k):
                copy_value(estimate, kept, key)
        carried_keys = [*_keyframe_keys(newest), *global_keys]
        carried = gtsam.Values()
        for key in carried_keys:
            copy_value(estimate, carried, key)
        information = self.isam.jointMarginalInformation(carried_keys).fullMatrix()
        prior = gtsam.NonlinearFactorGraph()
        prior.add(joint_gaussian_prior(carried_keys, carried, information))
        window = _Window(params, newest)
        window.isam.update(prior, carried)
        return window


def run_forward(
    builder: GraphBuilder, initial: InitialState, progress: Progress | None = None
) -> ForwardPass:
    """Run the windowed pass over every keyframe (see the module docstring)."""
    options = builder.options
    t_ns = builder.schedule.t_ns
    t_s = (t_ns - t_ns[0]).astype(np.float64) * _S_PER_NS
    count = len(t_ns)
    params = _isam2_params(options.relinearize_threshold, options.relinearize_skip)
    window = _Window(params, 0)
    recorder = _Recorder()
    start_values = gtsam.Values()
    global_keys = builder.global_keys()

    p_n = np.empty((count, 3))
    q_nb = np.empty((count, 4))
    v_n = np.empty((count, 3))
    c_n = np.empty((count, 3))
    covariances = {name: np.full((count, 3, 3), np.nan) for name in ("p", "theta", "v", "c")}
    update_s = np.empty(count)

    for k in range(count):
        clock = time.perf_counter()
        keys_j = KeyframeKeys.at(k)
        new = gtsam.NonlinearFactorGraph()
        isam = window.isam
        if k == 0:
            priors, values = builder.prior_factors(initial)
            recorder.add(priors + builder.keyframe_factors(0), new)
        else:
            keys_i = KeyframeKeys.at(k - 1)
            bias = isam.calculateEstimateConstantBias(keys_i.bias)
            state_i = gtsam.NavState(
                isam.calculateEstimatePose3(keys_i.pose),
                isam.calculateEstimatePoint3(keys_i.velocity),
            )
            pim, interval = builder.interval_factors(k, bias)
            predicted = pim.predict(state_i, bias)
            values = gtsam.Values()
            values.insert(keys_j.pose, predicted.pose())
            values.insert(keys_j.velocity, predicted.velocity())
            values.insert(keys_j.bias, bias)
            values.insert(keys_j.current, isam.calculateEstimatePoint3(keys_i.current))
            recorder.add(interval + builder.keyframe_factors(k), new)
        isam.update(new, values)
        window_full = t_s[k] - t_s[window.first] >= options.lag_s
        if window_full and k + 1 < count and builder.splits_no_span(k):
            window = window.close(params, k, global_keys, start_values)
            isam = window.isam
        update_s[k] = time.perf_counter() - clock
        pose = isam.calculateEstimatePose3(keys_j.pose)
        p_n[k] = pose.translation()
        q_nb[k] = R_to_quat_wxyz(pose.rotation().matrix())
        v_n[k] = isam.calculateEstimatePoint3(keys_j.velocity)
        c_n[k] = isam.calculateEstimatePoint3(keys_j.current)
        if options.causal_covariance:
            joint = isam.jointMarginalCovariance([keys_j.pose, keys_j.velocity, keys_j.current])
            full = joint.fullMatrix()  # pose (6), velocity (3), current (3)
            R_nb = pose.rotation().matrix()
            covariances["theta"][k] = full[:3, :3]
            covariances["p"][k] = R_nb @ full[3:6, 3:6] @ R_nb.T
            covariances["v"][k] = full[6:9, 6:9]
            covariances["c"][k] = full[9:12, 9:12]
        if progress is not None:
            progress.advance(1)

    final = window.isam.calculateEstimate()
    for key in [key for m in range(window.first, count) for key in _keyframe_keys(m)]:
        copy_value(final, start_values, key)
    for key in global_keys:
        copy_value(final, start_values, key)
    return ForwardPass(
        graph=recorder.graph,
        values=start_values,
        index=recorder.index(),
        causal=CausalTrajectory(
            p_n=p_n,
            q_nb_wxyz=q_nb,
            v_n=v_n,
            c_n=c_n,
            cov_p_n=covariances["p"],
            cov_theta_b=covariances["theta"],
            cov_v_n=covariances["v"],
            cov_c_n=covariances["c"],
        ),
        update_s=update_s,
    )
