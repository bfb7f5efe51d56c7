"""How the registrations' errors limit the terrain loop closures (docs/results.md).

    PYTHONPATH=. python scripts/terrain_loop_closure_errors.py --seed 1 \
        --closures registered true white shuffled negated

Simulates the loop-survey (A50 message with beam ranges) once and runs the rounds of
:func:`smoother.pipeline.terrain_loops.smooth_with_terrain_loops` with each closure's
measurement ``z`` (the two passes' relative position) taken as:

- ``registered``: from the registrations, as the product does;
- ``true``: the true relative position of the two keyframes (an oracle registration);
- ``white``: the true one plus white noise of the registered closures' error RMS per
  direction (drawn again in every round, seed 0);
- ``shuffled``: the true one plus the registered error of another closure of the round
  (a permutation, seed 0): the same errors, no longer tied to their crossings;
- ``negated``: the true one minus the registered error.

Per variant it prints the horizontal RMS error of every round's estimate against the
truth and the similarity of the error about the start (scale, rotation: the least-squares
fit ``e = [[a, -b], [b, a]] (p_true - p_true(0))``), and for ``registered`` the error of
the closures against the truth and its part along track, ``b (u_B - u_A)`` with ``u`` the
passes' directions of travel (the footprint moved along track by a tilt of the beams).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from smoother.estimate import Estimate, EstimatorOptions
from smoother.graph.run import SmootherState
from smoother.mapping.crossovers import Crossing
from smoother.pipeline import terrain_loops
from smoother.pipeline.terrain_loops import Closure, TerrainLoopRun
from smoother.simulate import DvlMessage, run_scenario
from smoother.simulate.mission import Simulation

FloatArray = NDArray[np.float64]
VARIANTS = ("registered", "true", "white", "shuffled", "negated")


def similarity_about_start(estimate: Estimate, sim: Simulation) -> tuple[float, float, float]:
    """Horizontal RMS error (m), and the scale (%) and rotation (deg) of its similarity fit
    about the start (module docstring)."""
    truth = sim.truth.at(estimate.t_ns).p_n[:, :2]
    error = estimate.p_n[:, :2] - truth
    d = truth - truth[0]
    A = np.zeros((2 * len(d), 2))
    A[0::2, 0], A[0::2, 1], A[1::2, 0], A[1::2, 1] = d[:, 0], -d[:, 1], d[:, 1], d[:, 0]
    (a, b), *_ = np.linalg.lstsq(A, error.reshape(-1), rcond=None)
    rms = float(np.sqrt(np.mean(np.sum(error**2, axis=1))))
    return rms, 100.0 * float(a), math.degrees(float(b))


@contextmanager
def closures_as(variant: str, sim: Simulation) -> Iterator[list[list[FloatArray]]]:
    """Within the block the closures' measurements are those of ``variant``; yields the
    registered closures' errors against the truth (3-vectors, m), one list per round."""
    registered: Callable[..., list[Closure]] = terrain_loops.closures_from_crossings
    rng = np.random.default_rng(0)
    errors: list[list[FloatArray]] = []

    def replaced(
        crossings: Sequence[Crossing],
        t_ns: NDArray[np.int64],
        p_n: FloatArray,
        sigma_floor_m: float,
    ) -> list[Closure]:
        closures = registered(crossings, t_ns, p_n, sigma_floor_m)
        p_true = sim.truth.at(t_ns).p_n
        true = [p_true[c.pair[1]] - p_true[c.pair[0]] for c in closures]
        error = [c.closure.measured_n - z for c, z in zip(closures, true, strict=True)]
        errors.append(error)
        if variant == "registered" or not closures:
            return closures
        sigma = float(np.sqrt(np.mean([e[:2] ** 2 for e in error])))
        if variant == "true":
            noise = [np.zeros(3) for _ in error]
        elif variant == "white":
            noise = [np.r_[rng.normal(0.0, sigma, 2), 0.0] for _ in error]
        elif variant == "shuffled":
            noise = [error[k] for k in rng.permutation(len(error))]
        else:
            noise = [-e for e in error]
        return [
            replace(c, closure=replace(c.closure, measured_n=z + n))
            for c, z, n in zip(closures, true, noise, strict=True)
        ]

    terrain_loops.closures_from_crossings = replaced
    try:
        yield errors
    finally:
        terrain_loops.closures_from_crossings = registered


@contextmanager
def capturing_estimates() -> Iterator[list[Estimate]]:
    """Within the block every round's estimate is also appended to the yielded list."""
    estimate_of = terrain_loops._estimate
    captured: list[Estimate] = []

    def capture(state: SmootherState, options: EstimatorOptions, first: Estimate) -> Estimate:
        captured.append(estimate_of(state, options, first))
        return captured[-1]

    terrain_loops._estimate = capture
    try:
        yield captured
    finally:
        terrain_loops._estimate = estimate_of


def along_track_bias(run: TerrainLoopRun, sim: Simulation, errors: list[FloatArray]) -> str:
    """The first round's closure errors against the truth: RMS, and the least-squares
    ``b`` of ``e = b (u_B - u_A)`` with the RMS left (m); errors over 1 m (a wrong
    registration) left out."""
    t_ns = run.estimate.t_ns
    v_true = sim.truth.at(t_ns).v_n[:, :2]
    u = v_true / np.linalg.norm(v_true, axis=1, keepdims=True)
    rows = [
        (e[:2], u[c.pair[1]] - u[c.pair[0]])
        for c, e in zip(run.rounds[0].closures, errors, strict=True)
        if np.linalg.norm(e[:2]) < 1.0
    ]
    e = np.concatenate([r[0] for r in rows])
    x = np.concatenate([r[1] for r in rows])
    b = float(e @ x / (x @ x))
    left = float(np.sqrt(np.mean((e - b * x) ** 2)))
    return (
        f"closure errors (round 1, {len(rows)} closures): RMS {np.sqrt(np.mean(e**2)):.3f} m "
        f"per direction, along track b = {b:+.3f} m, RMS left {left:.3f} m"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--duration", type=float, default=None, help="s (default: the scenario's)")
    parser.add_argument("--closures", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    args = parser.parse_args()
    sim = run_scenario(
        "loop-survey", seed=args.seed, duration_s=args.duration, dvl_message=DvlMessage.A50
    )
    print("| closures | round | horizontal RMS (m) | scale about the start (%) | rotation (deg) |")
    print("| --- | --- | ---: | ---: | ---: |")
    for variant in args.closures:
        with capturing_estimates() as captured, closures_as(variant, sim) as errors:
            run = terrain_loops.smooth_with_terrain_loops(
                sim.sensor_data, sim.config, EstimatorOptions()
            )
        labelled = [("without", run.first_estimate)]
        labelled += [(str(k), e) for k, e in enumerate(captured, start=1)]
        for label, estimate in labelled:
            rms, scale, rotation = similarity_about_start(estimate, sim)
            print(
                f"| {variant} | {label} | {rms:.3f} | {scale:+.3f} | {rotation:+.3f} |", flush=True
            )
        if variant == "registered" and run.rounds:
            print(f"# {along_track_bias(run, sim, errors[0])}", flush=True)


if __name__ == "__main__":
    main()
