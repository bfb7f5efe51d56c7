"""Terrain loop closures: the crossovers of the seabed map become factors of the smoother.

``reconstruct --terrain-loops`` (docs/terrain-loops.md). Rounds::

    smooth -> map -> register the crossings -> closures -> smooth again -> map -> ...

1. The smoother (``isam2``) runs once (:func:`smoother.graph.run.smooth`); its estimate is
   mapped (:func:`smoother.mapping.seabed_map.build_map`).
2. Every crossing whose registration fixes the horizontal offset in both directions
   (``determined``) or one (``partly determined``: across straight sand waves) becomes a
   closure between the keyframes nearest the two passes' ``t_closest_ns``
   (:func:`closures_from_crossings`). The registration's ``offset_n`` is ``e_B - e_A``,
   so with the map's own keyframe positions the measurement is
   ``z = (p_B - p_A) - offset_n``: the two passes' true relative position, whichever
   keyframes of the passes are chosen (the navigation error changes by millimetres
   between neighbouring keyframes). Its covariance is the registration's plus
   ``sigma_floor_m^2`` per direction: the registration's own sigma comes from the
   terrain's slopes only, and the registered offsets' errors on the simulated survey
   were 2-5 times larger (docs/results.md, "Seabed map").
3. The full pass again with the closures (:func:`smoother.graph.closures.resmooth`), then
   a new map. In that pass the magnetometer's heading error is a variable too (knots every
   ``heading_knot_s``, a random walk of ``heading_walk_deg_per_sqrt_h`` in round 1, in
   later rounds the walk the previous round's knots show, at most that and at least a
   tenth of it: :func:`estimated_heading_walk`): the drift the
   closures measure is mostly that error, and with every keyframe's heading held by the
   magnetometer to a fraction of a degree the closures could only bend the velocities.
   Round 1 uses a Huber kernel (convex: from the drifted first estimate every
   closure has a large error, and the agreeing majority moves the trajectory); later
   rounds a Cauchy kernel, whose weight ``1 / (1 + r^2 / k^2)`` vanishes for errors
   far beyond the others (a wrong registration on ambiguous terrain). A closure whose
   whitened error after the round exceeds ``reject_sigmas`` (Cauchy weight below 0.1
   by default) is rejected: in the Cauchy rounds the round is solved again without it
   (even at a small weight a wrong closure 50 sigmas off pulls, and the next map is made
   from this solution); the summary gives every closure's error in the final solve.
4. Stop when the closures measured on the new map agree with those just used: on the
   crossings in both, each new registered offset against the used closure's error in the
   solution (what the map should show if the registrations did not change with the
   trajectory they were made from), whitened by the new closure's covariance, over the
   crossings of the round's accepted closures; converged
   when the RMS of those changes is at most ``converged_sigmas`` (the offsets move by
   less than their own uncertainty: re-registering a new map of the same seabed moves
   each by a few centimetres whatever the trajectory, so the largest change over a
   hundred crossings never settles), at the latest after ``max_rounds``; at least two
   rounds (the Huber one and a Cauchy one). Each round also reports how far it moved the
   keyframes (``moved_rms_m``): the rotation and scale of the whole survey about its
   start, which no crossing sees, are held only by the priors and can keep moving by
   decimetres from round to round after the offsets agree; more rounds then do not
   reduce the error (docs/results.md). With ``hold_calibrations`` the mission-wide
   calibrations that scale or turn the whole survey (the DVL's scale factor and
   boresight, an AHRS's heading bias: :data:`smoother.graph.closures.CALIBRATION_KEYS`)
   stay at the first smoothing's values in every round.
5. The covariances of every round's estimate, the final one too, are the first
   smoothing's: those of the graph without closures, an upper bound (closures only add
   information), and what the map's per-point sigmas and search radii use. The
   smoother's marginals (:mod:`smoother.graph.marginals`) cut the graph after each
   keyframe; every closure open across a cut widens the frontier by a pose, so with the
   tens of closures of an hour's survey they cost many times the whole smoothing.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from smoother.config.model import Config
from smoother.errors import ConfigError
from smoother.estimate import Estimate, EstimatorOptions
from smoother.graph.closures import (
    CALIBRATION_KEYS,
    HeadingErrorModel,
    PositionClosure,
    closure_errors,
    heading_errors,
    keyframe_positions,
    keyframe_times,
    resmooth,
)
from smoother.graph.estimator import smoothed_estimate, smoother_options
from smoother.graph.run import ESTIMATOR_NAME, SmootherState, smooth, smoother_result
from smoother.mapping.crossovers import Crossing, CrossoverOptions
from smoother.mapping.registration import DETERMINED, PARTLY_DETERMINED, RegistrationOptions
from smoother.mapping.seabed_map import MapOptions, SeabedMap, build_map, crossover_summary
from smoother.progress import Progress
from smoother.streams import SensorData

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

#: Two closures belong to the same crossing when both passes' keyframes are this close (s).
_SAME_CROSSING_S = 10.0


def loop_map_options() -> MapOptions:
    """The rounds' maps: the plain map's options with each crossing registered over four
    grid phases (:class:`RegistrationOptions`). A closure carries the registered offset
    itself, and the cell quantisation left in a one-phase registration (a few centimetres,
    depending on where the cell edges fall) is the largest error of the closures on the
    simulated survey. Four phases make a round's map about 2.5 times as long as one phase
    (docs/results.md, "Terrain loop closures"; docs/benchmarks.md). The beams are placed
    without the DVL's tilt from the crossings (:mod:`smoother.mapping.beam_tilt`): with it
    the 2 h survey's closures did worse on two seeds of three (docs/terrain-loops.md)."""
    return MapOptions(
        crossovers=CrossoverOptions(registration=RegistrationOptions(grid_phases=4)),
        tilt=False,
    )


@dataclass(frozen=True)
class TerrainLoopOptions:
    """The rounds (module docstring): most rounds, the sigma added to each registration
    (m), the magnetometer heading error's knot spacing (s), random walk (deg/sqrt(h)) and
    first sigma (deg), whether the calibrations no crossing sees are held (step 4), the
    Huber threshold of round 1 and the Cauchy scale of later ones
    (sigmas), the whitened error beyond which a closure is rejected (sigmas), the RMS
    change of the measurements between rounds that counts as converged (their sigmas),
    and the map's options (:func:`loop_map_options`). The
    first knot's sigma is small: the closures see only how the
    heading error changes (a constant one rotates the whole survey about its start and
    moves no crossing), so the level stays the magnetometer's at the start."""

    max_rounds: int = 4
    sigma_floor_m: float = 0.1
    heading_knot_s: float = 120.0
    heading_walk_deg_per_sqrt_h: float = 2.0
    heading_first_sigma_deg: float = 0.1
    hold_calibrations: bool = True
    huber_k: float = 1.345
    cauchy_k: float = 3.0
    reject_sigmas: float = 9.0
    converged_sigmas: float = 0.5
    map: MapOptions = field(default_factory=loop_map_options)


@dataclass(frozen=True)
class Closure:
    """One crossing's closure: the crossing's index in its map, the keyframes of pass A
    and B, the registered offset (m, north, east) and status, the closure itself."""

    crossing: int
    status: str
    offset_n: FloatArray
    closure: PositionClosure

    @property
    def pair(self) -> tuple[int, int]:
        """The keyframes of pass A and B."""
        return self.closure.keyframe_a, self.closure.keyframe_b


def closures_from_crossings(
    crossings: Sequence[Crossing],
    t_ns: Int64Array,
    p_n: FloatArray,
    sigma_floor_m: float,
) -> list[Closure]:
    """The closures of ``crossings`` between keyframes at ``t_ns`` with positions ``p_n``
    (K, 3; the trajectory the map was made from), module docstring step 2."""
    out: list[Closure] = []
    floor2 = sigma_floor_m**2
    for index, crossing in enumerate(crossings):
        registration = crossing.registration
        if registration.status not in (DETERMINED, PARTLY_DETERMINED):
            continue
        a = _nearest(t_ns, crossing.pass_a.t_closest_ns)
        b = _nearest(t_ns, crossing.pass_b.t_closest_ns)
        if a >= b:
            continue
        offset = np.array([registration.offset_n[0], registration.offset_n[1], 0.0])
        if registration.status == DETERMINED:
            directions = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
            covariance = registration.cov_n + floor2 * np.eye(2)
        else:
            major = math.radians(registration.major_direction_deg)
            directions = np.array([[-math.sin(major), math.cos(major), 0.0]])
            covariance = np.array([[registration.sigma_minor_m**2 + floor2]])
        closure = PositionClosure(a, b, p_n[b] - p_n[a] - offset, directions, covariance)
        out.append(Closure(index, registration.status, registration.offset_n.copy(), closure))
    return out


def _nearest(t_ns: Int64Array, t: int) -> int:
    """The index of the instant of ``t_ns`` (increasing) nearest ``t``."""
    k = int(np.searchsorted(t_ns, t))
    if k == 0:
        return 0
    if k >= t_ns.size:
        return int(t_ns.size - 1)
    return k if t_ns[k] - t < t - t_ns[k - 1] else k - 1


@dataclass(frozen=True)
class Change:
    """How far the closures measured on a round's new map moved from those used in the
    round (:func:`_change`): the largest change (m) and the RMS of the changes whitened by
    each new closure's covariance (sigmas, over every direction of every closure), over
    the crossings in both rounds; inf when there is none."""

    largest_m: float
    rms_sigmas: float


def _finite(value: float) -> float | None:
    """``value``, or None (JSON null) when it is not finite."""
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class LoopRound:
    """One round: its kernel, the closures used, their whitened errors after the solve
    (sigmas), which were accepted, how far the closures measured on the new map moved from
    them (:class:`Change`), the RMS horizontal move of the keyframes in the round (m), the
    heading error's random walk it used (deg/sqrt(h)) and the time it took (s: solve,
    map)."""

    kernel: str
    closures: tuple[Closure, ...]
    errors: FloatArray
    accepted: NDArray[np.bool_]
    change: Change
    moved_rms_m: float
    heading_walk_deg_per_sqrt_h: float
    solve_s: float
    map_s: float

    def to_json(self) -> dict[str, Any]:
        """Plain values for summary.json."""
        return {
            "kernel": self.kernel,
            "closures": len(self.closures),
            "accepted": int(np.count_nonzero(self.accepted)),
            "rejected": int(np.count_nonzero(~self.accepted)),
            "largest_change_m": _finite(self.change.largest_m),
            "change_rms_sigmas": _finite(self.change.rms_sigmas),
            "moved_rms_m": self.moved_rms_m,
            "heading_walk_deg_per_sqrt_h": self.heading_walk_deg_per_sqrt_h,
            "solve_s": self.solve_s,
            "map_s": self.map_s,
            "closure_list": [
                {
                    "crossing": c.crossing,
                    "status": c.status,
                    "keyframes": list(c.pair),
                    "offset_n_m": c.offset_n.tolist(),
                    "measured_n_m": c.closure.measured_n.tolist(),
                    "sigma_m": np.sqrt(np.diag(c.closure.covariance)).tolist(),
                    "error_sigmas": float(e),
                    "accepted": bool(ok),
                }
                for c, e, ok in zip(self.closures, self.errors, self.accepted, strict=True)
            ],
        }


@dataclass(frozen=True)
class TerrainLoopRun:
    """The result: the final estimate and its map, the first estimate and map (before any
    closure), the rounds, whether they converged, the magnetometer's heading error
    estimated at the knots (rad), and the time of the first smoothing and in all (s)."""

    estimate: Estimate
    seabed: SeabedMap
    first_estimate: Estimate
    first_seabed: SeabedMap
    rounds: tuple[LoopRound, ...]
    converged: bool
    heading_error_rad: FloatArray
    smooth_s: float
    total_s: float

    def to_json(self) -> dict[str, Any]:
        """The ``terrain_loops`` entry of summary.json."""
        before = crossover_summary(self.first_seabed.crossings)
        after = crossover_summary(self.seabed.crossings)
        final = self.rounds[-1] if self.rounds else None
        return {
            "rounds": len(self.rounds),
            "converged": self.converged,
            "closures": 0 if final is None else len(final.closures),
            "accepted": 0 if final is None else int(np.count_nonzero(final.accepted)),
            "rejected": 0 if final is None else int(np.count_nonzero(~final.accepted)),
            "crossovers_before": {k: v for k, v in before.items() if k != "crossings"},
            "crossovers_after": {k: v for k, v in after.items() if k != "crossings"},
            "heading_error_knot_deg": np.degrees(self.heading_error_rad).tolist(),
            "smooth_s": self.smooth_s,
            "total_s": self.total_s,
            "round_list": [r.to_json() for r in self.rounds],
        }


def _change(
    previous: Sequence[Closure], current: Sequence[Closure], t_ns: Int64Array, p_n: FloatArray
) -> Change:
    """How far each closure measured on the new map (``current``; positions ``p_n`` at
    ``t_ns``) moved from the one of the same crossing used in the round (``previous``, the
    accepted closures: a rejected one is known to disagree; both passes' keyframes within
    ``_SAME_CROSSING_S``): the new registered offset minus
    the used closure's error in the solution, along the new closure's directions, over the
    crossings in both (a crossing whose registration passes its tests in one round only
    sits at their thresholds)."""
    window = round(_SAME_CROSSING_S * 1e9)
    moved_m: list[float] = []
    whitened: list[FloatArray] = []
    for closure in current:
        a, b = closure.pair
        near = [
            k
            for k, old in enumerate(previous)
            if abs(int(t_ns[old.pair[0]] - t_ns[a])) <= window
            and abs(int(t_ns[old.pair[1]] - t_ns[b])) <= window
        ]
        if not near:
            continue
        old = previous[near[0]]
        used_error = p_n[old.pair[1]] - p_n[old.pair[0]] - old.closure.measured_n
        offset = np.array([closure.offset_n[0], closure.offset_n[1], 0.0])
        moved = closure.closure.directions @ (offset - used_error)
        moved_m.append(float(np.linalg.norm(moved)))
        whitened.append(np.linalg.solve(np.linalg.cholesky(closure.closure.covariance), moved))
    if not moved_m:
        return Change(math.inf, math.inf)
    squares = np.concatenate(whitened) ** 2
    return Change(max(moved_m), float(np.sqrt(np.mean(squares))))


def _estimate(state: SmootherState, options: EstimatorOptions, first: Estimate) -> Estimate:
    """The state's estimate with the first estimate's covariances: those of the graph
    without closures (module docstring, step 5)."""
    estimate = smoothed_estimate(smoother_result(state), options)
    covariances = replace(
        estimate,
        cov_p_n=first.cov_p_n,
        cov_v_n=first.cov_v_n,
        cov_theta_b=first.cov_theta_b,
        cov_c_n=first.cov_c_n,
    )
    summary = {
        **estimate.summary,
        "final_horizontal_sigma_m": covariances.final_horizontal_sigma_m(),
        "covariances": "the smoother's without the terrain loop closures (an upper bound)",
    }
    return replace(covariances, summary=summary)


def check_terrain_loops(estimator: str, *, adapt_noise: bool) -> None:
    """ConfigError in one line unless terrain loops can run with these choices."""
    if estimator != ESTIMATOR_NAME:
        raise ConfigError(
            f"--terrain-loops closes loops in the smoother: use --estimator {ESTIMATOR_NAME} "
            f"(not {estimator})"
        )
    if adapt_noise:
        raise ConfigError("--terrain-loops and --adapt-noise cannot be combined: choose one")


def smooth_with_terrain_loops(
    data: SensorData,
    config: Config,
    options: EstimatorOptions,
    loops: TerrainLoopOptions | None = None,
    *,
    progress: Progress | None = None,
) -> TerrainLoopRun:
    """The rounds of the module docstring on one mission."""
    loops = loops or TerrainLoopOptions()
    started = time.perf_counter()
    state = smooth(data, config, smoother_options(options, config), progress=progress)
    first = smoothed_estimate(smoother_result(state), options)
    smooth_s = time.perf_counter() - started
    if progress is not None:
        progress.stage("map", total=None)
    first_seabed = build_map(first, data, config, loops.map)
    seabed, estimate = first_seabed, first
    t_ns, p_n = keyframe_times(state), keyframe_positions(state)
    closures = _closures(seabed, t_ns, p_n, loops)
    rounds: list[LoopRound] = []
    converged = not closures
    model = _heading_model(loops)
    while closures and len(rounds) < loops.max_rounds:
        kernel, parameter = _kernel(loops, first_round=not rounds)
        clock = time.perf_counter()
        state, errors, accepted = _solve(state, closures, loops, model, (kernel, parameter))
        before_n, p_n = p_n, keyframe_positions(state)
        moved = np.linalg.norm(p_n[:, :2] - before_n[:, :2], axis=1)
        moved_rms_m = float(np.sqrt(np.mean(moved**2)))
        solve_s = time.perf_counter() - clock
        clock = time.perf_counter()
        estimate = _estimate(state, options, first)
        seabed = build_map(estimate, data, config, loops.map)
        map_s = time.perf_counter() - clock
        following = _closures(seabed, t_ns, p_n, loops)
        kept = [c for c, ok in zip(closures, accepted, strict=True) if ok]
        change = _change(kept, following, t_ns, p_n)
        rounds.append(
            LoopRound(
                kernel=kernel,
                closures=tuple(closures),
                errors=errors,
                accepted=accepted,
                change=change,
                moved_rms_m=moved_rms_m,
                heading_walk_deg_per_sqrt_h=_deg_per_sqrt_h(model.walk_rad_per_sqrt_s),
                solve_s=solve_s,
                map_s=map_s,
            )
        )
        converged = len(rounds) >= 2 and change.rms_sigmas <= loops.converged_sigmas
        if converged:
            break
        model = estimated_heading_walk(model, heading_errors(state), loops)
        closures = following
    return TerrainLoopRun(
        estimate=estimate,
        seabed=seabed,
        first_estimate=first,
        first_seabed=first_seabed,
        rounds=tuple(rounds),
        converged=converged,
        heading_error_rad=heading_errors(state),
        smooth_s=smooth_s,
        total_s=time.perf_counter() - started,
    )


def _solve(
    state: SmootherState,
    closures: Sequence[Closure],
    loops: TerrainLoopOptions,
    model: HeadingErrorModel,
    kernel: tuple[str, float],
) -> tuple[SmootherState, FloatArray, NDArray[np.bool_]]:
    """One round's solve with the heading error ``model`` and the closures' ``kernel``
    (name, parameter), each closure's whitened error after it and which were accepted;
    the solve again without the rejected ones (module docstring, step 3)."""
    used = [c.closure for c in closures]
    name, parameter = kernel
    held = CALIBRATION_KEYS if loops.hold_calibrations else ()
    state = resmooth(state, used, name, parameter, heading_error=model, held=held)
    errors = closure_errors(state, used)
    accepted = errors <= loops.reject_sigmas
    if not accepted.all():
        kept = [c for c, ok in zip(used, accepted, strict=True) if ok]
        state = resmooth(state, kept, name, parameter, heading_error=model, held=held)
        errors = closure_errors(state, used)
    return state, errors, accepted


def _heading_model(loops: TerrainLoopOptions) -> HeadingErrorModel:
    """The heading error model of the options (SI units)."""
    return HeadingErrorModel(
        knot_s=loops.heading_knot_s,
        walk_rad_per_sqrt_s=math.radians(loops.heading_walk_deg_per_sqrt_h) / 60.0,
        first_sigma_rad=math.radians(loops.heading_first_sigma_deg),
    )


def estimated_heading_walk(
    model: HeadingErrorModel, knots_rad: FloatArray, loops: TerrainLoopOptions
) -> HeadingErrorModel:
    """The next round's heading error model: the random walk the knots just estimated show,
    ``sqrt(mean((E(j+1) - E(j))^2) / knot_s)`` (an empirical-Bayes step), between a tenth
    of the configured walk and the configured walk itself (module docstring, step 3)."""
    steps = np.diff(knots_rad)
    if steps.size < 2:
        return model
    configured = _heading_model(loops).walk_rad_per_sqrt_s
    walk = math.sqrt(float(np.mean(steps**2)) / model.knot_s)
    return replace(model, walk_rad_per_sqrt_s=min(max(walk, 0.1 * configured), configured))


def _deg_per_sqrt_h(rad_per_sqrt_s: float) -> float:
    """A random walk in deg/sqrt(h) from rad/sqrt(s)."""
    return math.degrees(rad_per_sqrt_s) * 60.0


def _kernel(loops: TerrainLoopOptions, *, first_round: bool) -> tuple[str, float]:
    """The closures' robust kernel and its parameter (sigmas): Huber in round 1, else Cauchy."""
    return ("huber", loops.huber_k) if first_round else ("cauchy", loops.cauchy_k)


def _closures(
    seabed: SeabedMap, t_ns: Int64Array, p_n: FloatArray, loops: TerrainLoopOptions
) -> list[Closure]:
    """The closures of a map made from the keyframes at ``t_ns`` with positions ``p_n``."""
    return closures_from_crossings(seabed.crossings, t_ns, p_n, loops.sigma_floor_m)
