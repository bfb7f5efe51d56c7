"""Accuracy of an estimated trajectory against a reference.

Against a timed reference (:class:`~smoother.evaluation.reference.TimedReference`),
at the estimate's stamps inside the reference's span, with position errors
``e_k = p_est_k - p_ref_k`` (m, NED):

- horizontal and 3-D RMS and maximum of ``|e_k|`` (horizontal: north, east),
  final error (last matched stamp);
- the same relative to the distance travelled ``L`` (3-D path length of the
  reference over the matched stamps), in percent;
- RPE per 10 m: for every start ``i``, the first ``j`` at which the reference
  has travelled 10 m further, the position drift accrued over the segment,
  ``|(p_est_j - p_est_i) - (p_ref_j - p_ref_i)|`` (m), its RMS and maximum and
  its RMS relative to the segment length (percent);
- heading error ``wrap(psi_est - psi_ref)`` (ZYX yaw), RMS and maximum, degrees;
- velocity error ``|v_est - v_ref|`` (3-D, m/s) RMS;
- water current error ``|c_est - c_ref|`` (horizontal, m/s) RMS, when both exist;
- position NEES ``e_k^T P_k^-1 e_k`` averaged over the stamps, when the estimate
  has position covariances (3 for a consistent estimator).

Against a surveyed path (:class:`~smoother.evaluation.reference.SurveyedPath`):
the distance of every estimated position from the polyline (horizontal for a
north,east path, 3-D when the path has depths), mean, RMS and maximum.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from smoother import quaternions
from smoother.errors import HydronavError
from smoother.estimate import Estimate
from smoother.evaluation.alignment import Alignment, RigidTransform, fit_alignment
from smoother.evaluation.reference import Reference, SurveyedPath, TimedReference
from smoother.rotations import wrap_angle

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

RPE_SEGMENT_M = 10.0
_MIN_MATCHED = 2
_POLYLINE_CHUNK = 4096


@dataclass(frozen=True)
class TrajectoryMetrics:
    """Errors of one estimate against a timed reference (m, m/s, deg, percent)."""

    samples: int
    duration_s: float
    distance_m: float
    rms_horizontal_m: float
    rms_3d_m: float
    max_horizontal_m: float
    max_3d_m: float
    final_horizontal_m: float
    final_3d_m: float
    rms_horizontal_pct_distance: float
    final_horizontal_pct_distance: float
    rpe_10m_segments: int
    rpe_10m_rms_m: float
    rpe_10m_max_m: float
    rpe_10m_rms_pct: float
    heading_rms_deg: float
    heading_max_deg: float
    velocity_rms_m_s: float
    current_rms_m_s: float | None
    position_nees_mean: float | None
    alignment: str
    alignment_transform: dict[str, float | list[float]] | None

    def as_dict(self) -> dict[str, object]:
        """Plain values for JSON (``None`` where a quantity is unknown)."""
        return {"kind": "trajectory", **asdict(self)}


@dataclass(frozen=True)
class PathMetrics:
    """Distances of an estimate from an untimed surveyed path (m)."""

    samples: int
    distance_m: float
    dimensions: str
    mean_distance_m: float
    rms_distance_m: float
    max_distance_m: float

    def as_dict(self) -> dict[str, object]:
        """Plain values for JSON."""
        return {"kind": "path", **asdict(self)}


Metrics = TrajectoryMetrics | PathMetrics


@dataclass(frozen=True)
class ErrorSeries:
    """Per-stamp errors of an estimate against a timed reference, for figures.

    ``t_ns`` (M,) matched stamps; ``e_p_n`` (M, 3) position error (m, NED);
    ``cov_p_n`` (M, 3, 3) the estimate's position covariance there (m^2, NED,
    rotated by the alignment) or ``None``.
    """

    t_ns: Int64Array
    e_p_n: FloatArray
    cov_p_n: FloatArray | None


def trajectory_errors(
    t_ns: Int64Array,
    p_n: FloatArray,
    reference: TimedReference,
    *,
    cov_p_n: FloatArray | None = None,
    transform: RigidTransform | None = None,
) -> ErrorSeries:
    """Position errors at the estimate stamps inside the reference span (after ``transform``)."""
    samples = reference.sample(t_ns)
    tf = transform or RigidTransform.identity()
    p = tf.points(np.asarray(p_n)[samples.inside])
    cov = None if cov_p_n is None else tf.covariances(np.asarray(cov_p_n)[samples.inside])
    return ErrorSeries(t_ns=samples.t_ns, e_p_n=p - samples.p_n, cov_p_n=cov)


def trajectory_metrics(
    t_ns: Int64Array,
    p_n: FloatArray,
    q_nb_wxyz: FloatArray,
    v_n: FloatArray,
    reference: TimedReference,
    *,
    c_n: FloatArray | None = None,
    cov_p_n: FloatArray | None = None,
    alignment: Alignment = Alignment.NONE,
    transform: RigidTransform | None = None,
) -> TrajectoryMetrics:
    """All metrics of an estimate (stamps ns; NED arrays as in the module docstring).

    The estimate is first aligned as ``alignment`` says (``transform``, when
    given, is that alignment already fitted, see :func:`fit_to_reference`).
    """
    samples = reference.sample(np.asarray(t_ns, dtype=np.int64))
    inside = samples.inside
    matched = int(inside.sum())
    if matched < _MIN_MATCHED:
        raise HydronavError(
            f"the estimate and the reference {reference.description} overlap in {matched} "
            "stamps: check that they come from the same mission and time base"
        )
    p_est = np.asarray(p_n)[inside]
    if transform is None:
        transform = fit_alignment(alignment, p_est, samples.p_n)
    p_est = transform.points(p_est)
    q_est = transform.attitudes(np.asarray(q_nb_wxyz)[inside])
    v_est = transform.vectors(np.asarray(v_n)[inside])

    e = p_est - samples.p_n
    horizontal = np.linalg.norm(e[:, :2], axis=1)
    full = np.linalg.norm(e, axis=1)
    distance = path_length(samples.p_n)
    rpe = relative_position_errors(p_est, samples.p_n, segment_m=RPE_SEGMENT_M)
    heading = np.abs(
        np.asarray(wrap_angle(quaternions.yaw(q_est) - quaternions.yaw(samples.q_nb_wxyz)))
    )

    current_rms = None
    if c_n is not None and samples.c_n is not None:
        c_est = transform.vectors(np.asarray(c_n)[inside])
        current_rms = _rms(np.linalg.norm((c_est - samples.c_n)[:, :2], axis=1))
    nees = None
    if cov_p_n is not None:
        values = position_nees(e, transform.covariances(np.asarray(cov_p_n)[inside]))
        nees = float(np.mean(values[np.isfinite(values)])) if np.isfinite(values).any() else None
    return TrajectoryMetrics(
        samples=matched,
        duration_s=float(samples.t_ns[-1] - samples.t_ns[0]) * 1e-9,
        distance_m=distance,
        rms_horizontal_m=_rms(horizontal),
        rms_3d_m=_rms(full),
        max_horizontal_m=float(horizontal.max()),
        max_3d_m=float(full.max()),
        final_horizontal_m=float(horizontal[-1]),
        final_3d_m=float(full[-1]),
        rms_horizontal_pct_distance=_percent(_rms(horizontal), distance),
        final_horizontal_pct_distance=_percent(float(horizontal[-1]), distance),
        rpe_10m_segments=int(rpe.errors_m.shape[0]),
        rpe_10m_rms_m=_rms(rpe.errors_m),
        rpe_10m_max_m=float(rpe.errors_m.max()) if rpe.errors_m.size else math.nan,
        rpe_10m_rms_pct=100.0 * _rms(rpe.errors_m / rpe.lengths_m)
        if rpe.errors_m.size
        else math.nan,
        heading_rms_deg=math.degrees(_rms(heading)),
        heading_max_deg=math.degrees(float(heading.max())),
        velocity_rms_m_s=_rms(np.linalg.norm(v_est - samples.v_n, axis=1)),
        current_rms_m_s=current_rms,
        position_nees_mean=nees,
        alignment=alignment.value,
        alignment_transform=None if alignment is Alignment.NONE else transform.as_dict(),
    )


def fit_to_reference(
    t_ns: Int64Array, p_n: FloatArray, reference: TimedReference, alignment: Alignment
) -> RigidTransform:
    """The ``alignment`` transform of positions ``p_n`` onto the reference at matched stamps."""
    if alignment is Alignment.NONE:
        return RigidTransform.identity()
    samples = reference.sample(np.asarray(t_ns, dtype=np.int64))
    return fit_alignment(alignment, np.asarray(p_n)[samples.inside], samples.p_n)


@dataclass(frozen=True)
class Evaluation:
    """One estimate against one reference: its metrics, the alignment applied (identity
    without one) and, for a timed reference, the per-stamp position errors."""

    estimator: str
    metrics: Metrics
    transform: RigidTransform
    errors: ErrorSeries | None


def evaluate_estimate(
    estimate: Estimate, reference: Reference, alignment: Alignment = Alignment.NONE
) -> Evaluation:
    """Metrics, alignment and error series of ``estimate`` against ``reference``."""
    if isinstance(reference, SurveyedPath):
        if alignment is not Alignment.NONE:
            raise HydronavError(
                f"alignment needs a timed reference; {reference.description} is an untimed "
                "path: drop --align or give a TUM trajectory"
            )
        return Evaluation(
            estimator=estimate.estimator,
            metrics=path_metrics(estimate.p_n, reference),
            transform=RigidTransform.identity(),
            errors=None,
        )
    transform = fit_to_reference(estimate.t_ns, estimate.p_n, reference, alignment)
    metrics = trajectory_metrics(
        estimate.t_ns,
        estimate.p_n,
        estimate.q_nb_wxyz,
        estimate.v_n,
        reference,
        c_n=estimate.c_n,
        cov_p_n=estimate.cov_p_n,
        alignment=alignment,
        transform=transform,
    )
    errors = trajectory_errors(
        estimate.t_ns, estimate.p_n, reference, cov_p_n=estimate.cov_p_n, transform=transform
    )
    return Evaluation(
        estimator=estimate.estimator, metrics=metrics, transform=transform, errors=errors
    )


def path_metrics(p_n: FloatArray, path: SurveyedPath) -> PathMetrics:
    """Distance statistics of estimated positions (N, 3) from a surveyed polyline."""
    p = np.asarray(p_n, dtype=float)
    dims = path.points_n.shape[1]
    d = distance_to_polyline(p[:, :dims], path.points_n)
    return PathMetrics(
        samples=int(p.shape[0]),
        distance_m=path_length(p),
        dimensions="3-D" if dims == 3 else "horizontal",
        mean_distance_m=float(np.mean(d)),
        rms_distance_m=_rms(d),
        max_distance_m=float(np.max(d)),
    )


def path_length(p_n: FloatArray) -> float:
    """Length (m) of the polyline through positions (N, 3): ``sum |p_k+1 - p_k|``."""
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(p_n), axis=0), axis=1)))


@dataclass(frozen=True)
class RelativeErrors:
    """Drift per segment (m) and the reference's length of each segment (m)."""

    errors_m: FloatArray
    lengths_m: FloatArray


def relative_position_errors(
    p_est: FloatArray, p_ref: FloatArray, *, segment_m: float = RPE_SEGMENT_M
) -> RelativeErrors:
    """Drift over segments of ``segment_m`` travelled along the reference.

    For each start ``i`` the end ``j`` is the first sample whose cumulative
    reference distance is at least ``segment_m`` beyond that of ``i``; the
    error is ``|(p_est_j - p_est_i) - (p_ref_j - p_ref_i)|``. Starts with no
    such ``j`` (the last ``segment_m`` of the mission) are left out.
    """
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p_ref, axis=0), axis=1))])
    j = np.searchsorted(s, s + segment_m, side="left")
    valid = j < s.shape[0]
    i = np.flatnonzero(valid)
    j = j[valid]
    drift = (p_est[j] - p_est[i]) - (p_ref[j] - p_ref[i])
    return RelativeErrors(errors_m=np.linalg.norm(drift, axis=1), lengths_m=s[j] - s[i])


def position_nees(e_p_n: FloatArray, cov_p_n: FloatArray) -> FloatArray:
    """``e_k^T P_k^-1 e_k`` per stamp for errors (N, 3) and covariances (N, 3, 3).

    NaN where ``P_k`` is not finite and positive definite (an estimator that
    gives no covariance there).
    """
    out = np.full(e_p_n.shape[0], np.nan)
    finite = np.all(np.isfinite(cov_p_n), axis=(1, 2))
    usable = np.flatnonzero(finite)
    if usable.size:
        symmetric = 0.5 * (cov_p_n[usable] + np.swapaxes(cov_p_n[usable], 1, 2))
        definite = np.linalg.eigvalsh(symmetric)[:, 0] > 0.0
        usable = usable[definite]
        solved = np.linalg.solve(symmetric[definite], e_p_n[usable][:, :, None])[:, :, 0]
        out[usable] = np.einsum("ni,ni->n", e_p_n[usable], solved)
    return out


def distance_to_polyline(points: FloatArray, vertices: FloatArray) -> FloatArray:
    """Shortest distance (m) of each point (N, D) to the polyline through ``vertices`` (M, D).

    Per segment ``a -> b``: the closest point is ``a + clip(((p - a).(b - a)) / |b - a|^2,
    0, 1) (b - a)``; the minimum over segments is taken, in chunks of points.
    """
    a = vertices[:-1]
    ab = vertices[1:] - a
    ab2 = np.maximum(np.einsum("md,md->m", ab, ab), np.finfo(float).tiny)
    out = np.empty(points.shape[0])
    for start in range(0, points.shape[0], _POLYLINE_CHUNK):
        p = points[start : start + _POLYLINE_CHUNK]
        ap = p[:, None, :] - a[None, :, :]
        u = np.clip(np.einsum("nmd,md->nm", ap, ab) / ab2, 0.0, 1.0)
        gap = ap - u[:, :, None] * ab[None, :, :]
        out[start : start + p.shape[0]] = np.sqrt(
            np.min(np.einsum("nmd,nmd->nm", gap, gap), axis=1)
        )
    return out


def _rms(values: FloatArray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else math.nan


def _percent(value: float, distance: float) -> float:
    return 100.0 * value / distance if distance > 0.0 else math.nan
