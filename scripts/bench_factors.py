"""Benchmark the factor library: linearize cost per factor, per keyframe, and inside iSAM2.

Run by hand (never from the tests)::

    python scripts/bench_factors.py                  # 1k and 10k keyframes
    python scripts/bench_factors.py --keyframes 500 2000 --repeats 500

Three measurements:

1. ``factor.linearize(values)`` per factor on a Python-held ``gtsam.Values``
   (a Python ``CustomFactor`` callback then receives the container without a
   copy), in microseconds.
2. One keyframe's factors together (IMU + DVL + heading + depth + surge +
   current), linearized as one graph on the same Values.
3. iSAM2 incremental updates, one keyframe per update, on a noiseless steady
   turn: the mean update time of the last 100 keyframes of graphs of each
   length (the earlier keyframes loaded as one batch of built-in factors),
   with the full factor set (three Python CustomFactors per keyframe) and
   with built-in factors only (the magnetometer as the built-in direction
   factor, a NED velocity prior standing in for the DVL, no surge factor).
   Inside iSAM2 the callback receives iSAM2's own C++ Values, which the
   binding copies whole for every call; the last column is one plain C++ copy
   of a Values of that length (``gtsam.Values(values)``), a lower bound on what
   each callback pays.

Times are CPU time of this process (``time.process_time``), and linearize
times the best of five batches (as ``timeit`` reports): both keep other
processes on a shared machine out of the numbers.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import gtsam
import numpy as np

from factors.axis_integration import ThrustSegments
from factors.axis_parameters import AxisParameters
from factors.current import current_prior_factor, current_random_walk_factor
from factors.depth import depth_factor
from factors.dvl import dvl_factor
from factors.heading import (
    direction_sigma,
    field_declination,
    field_direction_factor,
    heading_factor,
)
from factors.hydrodynamic_speed import hydrodynamic_speed_factor
from factors.imu import combined_imu_factor, make_preintegration_params, preintegrate
from factors.keys import KeyframeKeys

GRAVITY = 9.81
KEYFRAME_DT_S = 0.5
IMU_RATE_HZ = 100.0
THRUST_RATE_HZ = 20.0
SURGE_SPEED = 1.0  # m/s
YAW_RATE = 0.02  # rad/s
DEPTH_M = 10.0
FIELD_N = np.array([15661e-9, 1103e-9, 47978e-9])  # T, Lake Vaettern
T_B_DVL = np.array([0.2, 0.0, 0.3])
T_B_DEPTH = np.array([-0.3, 0.0, -0.1])
SURGE = AxisParameters(mass=113.0, linear_drag=30.0, quadratic_drag=80.0)
TIMED_UPDATES = 100


@dataclass(frozen=True)
class Scenario:
    """A steady turn at constant depth and surge speed, still water, ideal sensors."""

    pim: gtsam.PreintegratedCombinedMeasurements
    omega_b: np.ndarray
    segments: ThrustSegments

    def pose(self, k: int) -> gtsam.Pose3:
        t = k * KEYFRAME_DT_S
        radius = SURGE_SPEED / YAW_RATE
        yaw = YAW_RATE * t
        position = np.array([radius * np.sin(yaw), radius * (1.0 - np.cos(yaw)), DEPTH_M])
        return gtsam.Pose3(gtsam.Rot3.Rz(yaw), position)

    def velocity(self, k: int) -> np.ndarray:
        return np.asarray(self.pose(k).rotation().rotate(np.array([SURGE_SPEED, 0.0, 0.0])))


def make_scenario() -> Scenario:
    """IMU samples of the steady turn (identical every interval) and the holding thrust."""
    omega_b = np.array([0.0, 0.0, YAW_RATE])
    f_b = np.array([0.0, YAW_RATE * SURGE_SPEED, -GRAVITY])
    params = make_preintegration_params(
        gyro_noise_density=3.4e-4,
        accel_noise_density=4e-3,
        gyro_bias_random_walk=3.9e-5,
        accel_bias_random_walk=6e-3,
        R_b_imu=np.eye(3),
        t_b_imu=np.zeros(3),
        gravity=GRAVITY,
    )
    count = round(IMU_RATE_HZ * KEYFRAME_DT_S)
    t_ns = np.arange(count, dtype=np.int64) * round(1e9 / IMU_RATE_HZ)
    pim = preintegrate(
        params,
        t_ns,
        np.tile(f_b, (count, 1)),
        np.tile(omega_b, (count, 1)),
        t_start_ns=0,
        t_end_ns=round(KEYFRAME_DT_S * 1e9),
        bias=gtsam.imuBias.ConstantBias(),
    )
    thrust = SURGE.linear_drag * SURGE_SPEED + SURGE.quadratic_drag * SURGE_SPEED**2
    segment_count = round(THRUST_RATE_HZ * KEYFRAME_DT_S)
    segments = ThrustSegments(
        np.full(segment_count, KEYFRAME_DT_S / segment_count), np.full(segment_count, thrust)
    )
    return Scenario(pim, omega_b, segments)


def keyframe_factors(
    scenario: Scenario, k: int, *, builtin_only: bool
) -> list[gtsam.NonlinearFactor]:
    """The factors that arrive with keyframe ``k`` (k >= 1)."""
    keys_i, keys_j = KeyframeKeys.at(k - 1), KeyframeKeys.at(k)
    pose = scenario.pose(k)
    R_nb = pose.rotation().matrix()
    field_mag = R_nb.T @ FIELD_N
    depth = float(pose.translation()[2] + (R_nb @ T_B_DEPTH)[2])
    factors: list[gtsam.NonlinearFactor] = [
        combined_imu_factor(scenario.pim, keys_i, keys_j),
        depth_factor(keys_j.pose, depth, t_b_depth=T_B_DEPTH, sigma=0.01),
        current_random_walk_factor(
            keys_i.current, keys_j.current, KEYFRAME_DT_S, q_horizontal=0.01
        ),
    ]
    if builtin_only:
        factors += [
            field_direction_factor(
                keys_j.pose,
                field_mag,
                R_b_mag=np.eye(3),
                field_n=FIELD_N,
                sigma=direction_sigma(5e-8, FIELD_N),
            ),
            gtsam.PriorFactorVector(
                keys_j.velocity, scenario.velocity(k), gtsam.noiseModel.Isotropic.Sigma(3, 0.01)
            ),
        ]
        return factors
    v_b = R_nb.T @ scenario.velocity(k)
    factors += [
        dvl_factor(
            keys_j,
            v_b + np.cross(scenario.omega_b, T_B_DVL),
            scenario.omega_b,
            R_b_dvl=np.eye(3),
            t_b_dvl=T_B_DVL,
            R_b_imu=np.eye(3),
            sigma=0.01,
        ),
        heading_factor(
            keys_j.pose,
            field_mag,
            R_b_mag=np.eye(3),
            declination=field_declination(FIELD_N),
            sigma=0.01,
        ),
        hydrodynamic_speed_factor(keys_i, keys_j, scenario.segments, SURGE, sigma=0.02),
    ]
    return factors


def keyframe_values(scenario: Scenario, k: int) -> gtsam.Values:
    keys = KeyframeKeys.at(k)
    values = gtsam.Values()
    values.insert(keys.pose, scenario.pose(k))
    values.insert(keys.velocity, scenario.velocity(k))
    values.insert(keys.bias, gtsam.imuBias.ConstantBias())
    values.insert(keys.current, np.zeros(3))
    return values


def start_priors(scenario: Scenario) -> gtsam.NonlinearFactorGraph:
    keys = KeyframeKeys.at(0)
    graph = gtsam.NonlinearFactorGraph()
    graph.add(
        gtsam.PriorFactorPose3(
            keys.pose, scenario.pose(0), gtsam.noiseModel.Isotropic.Sigma(6, 0.01)
        )
    )
    graph.add(
        gtsam.PriorFactorVector(
            keys.velocity, scenario.velocity(0), gtsam.noiseModel.Isotropic.Sigma(3, 0.1)
        )
    )
    graph.add(
        gtsam.PriorFactorConstantBias(
            keys.bias, gtsam.imuBias.ConstantBias(), gtsam.noiseModel.Isotropic.Sigma(6, 0.01)
        )
    )
    graph.add(current_prior_factor(keys.current))
    return graph


def best_microseconds(action: Callable[[], object], repeats: int, batches: int = 5) -> float:
    """Best over ``batches`` of the mean CPU time of ``repeats`` calls, microseconds."""
    action()
    means = []
    for _ in range(batches):
        start = time.process_time()
        for _ in range(repeats):
            action()
        means.append((time.process_time() - start) / repeats * 1e6)
    return min(means)


def bench_linearize(scenario: Scenario, repeats: int) -> None:
    values = keyframe_values(scenario, 0)
    values.insert(keyframe_values(scenario, 1))
    full = keyframe_factors(scenario, 1, builtin_only=False)
    builtin = keyframe_factors(scenario, 1, builtin_only=True)
    named = {
        "IMU (CombinedImuFactor, built-in)": full[0],
        "depth (GPSFactorArm, built-in)": full[1],
        "current random walk (BetweenFactorPoint3, built-in)": full[2],
        "field direction (AttitudeFactorPose3, built-in)": builtin[3],
        "DVL (CustomFactor)": full[3],
        "heading (CustomFactor)": full[4],
        f"surge (CustomFactor, {scenario.segments.force_n.size} segments)": full[5],
    }
    print("## linearize per factor, Python-held Values")
    print("| factor | us |")
    print("| --- | ---: |")
    for name, factor in named.items():
        cost = best_microseconds(partial(factor.linearize, values), repeats)
        print(f"| {name} | {cost:.1f} |")
    for label, factors in (("all", full), ("built-in stand-ins", builtin)):
        graph = gtsam.NonlinearFactorGraph()
        for factor in factors:
            graph.add(factor)
        cost = best_microseconds(partial(graph.linearize, values), repeats)
        print(f"| one keyframe, {label} ({graph.size()} factors) | {cost:.1f} |")


def bench_values_copy(scenario: Scenario, keyframes: int) -> float:
    """CPU time (ms) of one C++ copy of a mission's Values: what each callback pays in iSAM2."""
    values = gtsam.Values()
    for k in range(keyframes + 1):
        values.insert(keyframe_values(scenario, k))
    return best_microseconds(partial(gtsam.Values, values), 5) * 1e-3


def bench_isam2(scenario: Scenario, keyframes: int, *, builtin_only: bool) -> float:
    """Mean iSAM2 update time (ms CPU) of keyframes ``keyframes - 99 .. keyframes``.

    The first ``keyframes - 100`` keyframes go into iSAM2 as one batch update
    of built-in factors (building them with CustomFactors would itself cost
    one whole-Values copy per callback: hours at 10k keyframes); the last 100
    arrive one per update with the factor set under test and are timed. The
    timed updates see iSAM2 holding the full mission's variables.
    """
    timed = min(TIMED_UPDATES, keyframes)
    isam = gtsam.ISAM2()
    graph, values = start_priors(scenario), keyframe_values(scenario, 0)
    for k in range(1, keyframes - timed + 1):
        for factor in keyframe_factors(scenario, k, builtin_only=True):
            graph.add(factor)
        values.insert(keyframe_values(scenario, k))
    isam.update(graph, values)
    elapsed = 0.0
    for k in range(keyframes - timed + 1, keyframes + 1):
        graph = gtsam.NonlinearFactorGraph()
        for factor in keyframe_factors(scenario, k, builtin_only=builtin_only):
            graph.add(factor)
        values = keyframe_values(scenario, k)
        start = time.process_time()
        isam.update(graph, values)
        elapsed += time.process_time() - start
    return elapsed / timed * 1e3


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keyframes", type=int, nargs="+", default=[1000, 10000])
    parser.add_argument("--repeats", type=int, default=1000)
    args = parser.parse_args(argv)
    scenario = make_scenario()
    bench_linearize(scenario, args.repeats)
    print()
    print("## iSAM2 update per keyframe (mean of the last 100), ms CPU")
    print("| keyframes | all factors | built-in only | one copy of the Values |")
    print("| ---: | ---: | ---: | ---: |")
    for keyframes in args.keyframes:
        full = bench_isam2(scenario, keyframes, builtin_only=False)
        builtin = bench_isam2(scenario, keyframes, builtin_only=True)
        copy = bench_values_copy(scenario, keyframes)
        print(f"| {keyframes} | {full:.2f} | {builtin:.2f} | {copy:.2f} |")


if __name__ == "__main__":
    main()
