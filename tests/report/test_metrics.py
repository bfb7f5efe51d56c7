"""Metrics on hand-made trajectories with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smoother.errors import HydronavError
from smoother.evaluation.alignment import Alignment
from smoother.evaluation.metrics import (
    distance_to_polyline,
    path_length,
    path_metrics,
    position_nees,
    relative_position_errors,
    trajectory_metrics,
)
from smoother.evaluation.reference import SurveyedPath, TimedReference
from tests.report.trajectories import (
    lawnmower,
    lawnmower_reference,
    seconds,
    stamps,
    yaw_quaternions,
)


def _straight_north(duration_s: float = 100.0, rate_hz: float = 1.0) -> TimedReference:
    t_ns = stamps(duration_s, rate_hz)
    t = seconds(t_ns)
    p = np.stack([t, np.zeros_like(t), np.full_like(t, 2.0)], axis=1)  # 1 m/s north
    v = np.tile([1.0, 0.0, 0.0], (t.shape[0], 1))
    return TimedReference(
        t_ns=t_ns,
        p_n=p,
        q_nb_wxyz=yaw_quaternions(0.02 * t),  # slow turn of the attitude, 2 rad over 100 s
        v_n=v,
        velocity_measured=True,
        c_n=None,
        description="straight line",
    )


def test_truth_against_itself_is_zero() -> None:
    ref = lawnmower_reference(300.0, 20.0)
    m = trajectory_metrics(ref.t_ns, ref.p_n, ref.q_nb_wxyz, ref.v_n, ref, c_n=ref.c_n)
    assert m.samples == ref.t_ns.shape[0]
    for value in (
        m.rms_horizontal_m,
        m.rms_3d_m,
        m.max_3d_m,
        m.final_3d_m,
        m.rpe_10m_rms_m,
        m.heading_rms_deg,
        m.velocity_rms_m_s,
        m.current_rms_m_s,
    ):
        assert value == pytest.approx(0.0, abs=1e-9)
    assert m.distance_m == pytest.approx(150.0, rel=1e-3)  # 300 s at 0.5 m/s (+ tiny heave)


def test_known_offset_gives_that_error() -> None:
    ref = lawnmower_reference(300.0, 20.0)
    offset = np.array([3.0, 4.0, 12.0])
    m = trajectory_metrics(ref.t_ns, ref.p_n + offset, ref.q_nb_wxyz, ref.v_n, ref)
    assert m.rms_horizontal_m == pytest.approx(5.0)
    assert m.max_horizontal_m == pytest.approx(5.0)
    assert m.final_horizontal_m == pytest.approx(5.0)
    assert m.rms_3d_m == pytest.approx(13.0)
    assert m.final_3d_m == pytest.approx(13.0)
    assert m.rms_horizontal_pct_distance == pytest.approx(100.0 * 5.0 / m.distance_m)
    assert m.rpe_10m_rms_m == pytest.approx(0.0, abs=1e-9)  # a constant offset does not drift
    assert m.current_rms_m_s is None  # the estimate has no current


def test_interpolates_reference_at_estimate_stamps_only_in_overlap() -> None:
    ref = _straight_north(100.0, 1.0)
    t_est = stamps(120.0, 10.0, start_s=-10.0)  # starts 10 s before and ends 10 s after
    t = seconds(t_est)
    p_est = np.stack([t, np.zeros_like(t), np.full_like(t, 2.0)], axis=1)
    m = trajectory_metrics(
        t_est, p_est, yaw_quaternions(0.02 * t), np.tile([1.0, 0, 0], (t.shape[0], 1)), ref
    )
    assert m.samples == 1001  # 0..100 s at 10 Hz
    assert m.duration_s == pytest.approx(100.0)
    assert m.rms_3d_m == pytest.approx(0.0, abs=1e-9)  # linear interpolation is exact here
    assert m.heading_rms_deg == pytest.approx(0.0, abs=1e-6)  # slerp is exact for a steady turn


def test_no_overlap_is_an_error_naming_the_reference() -> None:
    ref = _straight_north(100.0, 1.0)
    t_est = stamps(10.0, 10.0, start_s=500.0)
    p = np.zeros((t_est.shape[0], 3))
    with pytest.raises(HydronavError, match="straight line"):
        trajectory_metrics(t_est, p, yaw_quaternions(np.zeros(t_est.shape[0])), p, ref)


def test_scale_error_gives_rpe_of_the_scale_and_final_error() -> None:
    ref = _straight_north(100.0, 10.0)
    scale = 1.01
    p_est = ref.p_n.copy()
    p_est[:, 0] *= scale
    m = trajectory_metrics(ref.t_ns, p_est, ref.q_nb_wxyz, ref.v_n, ref)
    assert m.rpe_10m_rms_pct == pytest.approx(1.0, rel=1e-9)
    assert m.rpe_10m_rms_m == pytest.approx(0.1, rel=0.02)  # segments of 10.0-10.1 m
    assert m.rpe_10m_segments == 901  # starts up to 90 m
    assert m.final_horizontal_m == pytest.approx(1.0)
    assert m.final_horizontal_pct_distance == pytest.approx(1.0)
    assert m.max_horizontal_m == pytest.approx(1.0)
    expected_rms = 0.01 * math.sqrt(np.mean(ref.p_n[:, 0] ** 2))
    assert m.rms_horizontal_m == pytest.approx(expected_rms)


def test_heading_error_is_wrapped() -> None:
    ref = lawnmower_reference(200.0, 10.0)
    _, _, heading = lawnmower(ref.t_ns)
    m = trajectory_metrics(
        ref.t_ns, ref.p_n, yaw_quaternions(heading + np.deg2rad(5.0)), ref.v_n, ref
    )
    assert m.heading_rms_deg == pytest.approx(5.0)
    assert m.heading_max_deg == pytest.approx(5.0)
    t_ns = stamps(10.0, 1.0)
    n = t_ns.shape[0]
    across = TimedReference(
        t_ns=t_ns,
        p_n=np.zeros((n, 3)),
        q_nb_wxyz=yaw_quaternions(np.full(n, np.deg2rad(179.0))),
        v_n=np.zeros((n, 3)),
        velocity_measured=True,
        c_n=None,
        description="across the wrap",
    )
    m = trajectory_metrics(
        t_ns, np.zeros((n, 3)), yaw_quaternions(np.full(n, np.deg2rad(-179.0))), np.zeros((n, 3)),
        across,
    )  # fmt: skip
    assert m.heading_rms_deg == pytest.approx(2.0)


def test_velocity_and_current_errors() -> None:
    ref = lawnmower_reference(100.0, 10.0)
    assert ref.c_n is not None
    v_est = ref.v_n + np.array([0.3, 0.0, 0.4])
    c_est = ref.c_n + np.array([0.03, 0.04, 7.0])  # the down part is not counted
    m = trajectory_metrics(ref.t_ns, ref.p_n, ref.q_nb_wxyz, v_est, ref, c_n=c_est)
    assert m.velocity_rms_m_s == pytest.approx(0.5)
    assert m.current_rms_m_s == pytest.approx(0.05)


def test_position_nees() -> None:
    e = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, 1.0]])
    cov = np.stack([np.eye(3), np.diag([1.0, 4.0, 1.0]), 2.0 * np.eye(3)])
    assert position_nees(e, cov) == pytest.approx([1.0, 1.0, 1.5])
    unknown = cov.copy()
    unknown[1] = np.nan  # no covariance at this stamp
    unknown[2] = 0.0  # a degenerate one
    nees = position_nees(e, unknown)
    assert nees[0] == pytest.approx(1.0)
    assert np.isnan(nees[1:]).all()
    ref = lawnmower_reference(100.0, 10.0)
    n = ref.t_ns.shape[0]
    sigma = 0.5
    m = trajectory_metrics(
        ref.t_ns, ref.p_n + np.array([sigma, 0.0, 0.0]), ref.q_nb_wxyz, ref.v_n, ref,
        cov_p_n=np.tile(np.eye(3) * sigma**2, (n, 1, 1)),
    )  # fmt: skip
    assert m.position_nees_mean == pytest.approx(1.0)


def test_relative_errors_on_a_turning_path() -> None:
    t_ns = stamps(400.0, 10.0)
    p, _, _ = lawnmower(t_ns)
    rng = np.random.default_rng(3)
    drift = np.cumsum(rng.normal(0.0, 0.01, size=p.shape), axis=0)
    rpe = relative_position_errors(p + drift, p, segment_m=10.0)
    assert np.all(rpe.lengths_m >= 10.0)
    assert np.all(rpe.lengths_m < 10.06)  # 0.05 m between samples
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    i = 123
    j = int(np.argmax(s >= s[i] + 10.0))
    assert rpe.errors_m[i] == pytest.approx(np.linalg.norm(drift[j] - drift[i]))


def test_path_length() -> None:
    assert path_length(np.array([[0.0, 0, 0], [3, 4, 0], [3, 4, 12]])) == pytest.approx(17.0)


def test_distance_to_a_known_polyline() -> None:
    vertices = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    points = np.array([[5.0, 2.0], [12.0, 5.0], [-3.0, -4.0], [11.0, 11.0], [10.0, 0.0]])
    expected = [2.0, 2.0, 5.0, math.sqrt(2.0), 0.0]
    assert distance_to_polyline(points, vertices) == pytest.approx(expected)


def test_path_metrics_horizontal_and_3d() -> None:
    path2 = SurveyedPath(points_n=np.array([[0.0, 0.0], [0.0, 50.0]]), description="cable")
    p = np.array([[1.0, 0.0, 3.0], [-1.0, 10.0, 3.0], [2.0, 20.0, 3.0], [0.0, 30.0, 3.0]])
    m = path_metrics(p, path2)
    assert m.dimensions == "horizontal"
    assert m.mean_distance_m == pytest.approx(1.0)
    assert m.rms_distance_m == pytest.approx(math.sqrt(6.0 / 4.0))
    assert m.max_distance_m == pytest.approx(2.0)
    path3 = SurveyedPath(points_n=np.array([[0.0, 0.0, 0.0], [0.0, 50.0, 0.0]]), description="c")
    m3 = path_metrics(p, path3)
    assert m3.dimensions == "3-D"
    assert m3.max_distance_m == pytest.approx(math.sqrt(13.0))


def test_alignment_is_reported_and_removes_a_rigid_error() -> None:
    ref = lawnmower_reference(300.0, 10.0)
    yaw = np.deg2rad(10.0)
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    t = np.array([5.0, -2.0, 0.5])
    # an estimate in a frame rotated by 10 deg and shifted: p_est = R^T (p_ref - t)
    p_est = (ref.p_n - t) @ R
    v_est = ref.v_n @ R
    q_est = yaw_quaternions(lawnmower(ref.t_ns)[2] - yaw)
    raw = trajectory_metrics(ref.t_ns, p_est, q_est, v_est, ref)
    assert raw.rms_horizontal_m > 3.0
    assert raw.heading_rms_deg == pytest.approx(10.0)
    assert raw.alignment == "none"
    assert raw.alignment_transform is None
    for mode in (Alignment.SE3, Alignment.YAW):
        m = trajectory_metrics(ref.t_ns, p_est, q_est, v_est, ref, alignment=mode)
        assert m.rms_3d_m == pytest.approx(0.0, abs=1e-8)
        assert m.heading_rms_deg == pytest.approx(0.0, abs=1e-6)
        assert m.velocity_rms_m_s == pytest.approx(0.0, abs=1e-9)
        assert m.alignment == mode.value
        assert m.alignment_transform is not None
        assert m.alignment_transform["yaw_deg"] == pytest.approx(10.0)
