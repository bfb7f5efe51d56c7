"""Umeyama alignment recovers known transforms; references load from their files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from smoother import quaternions
from smoother.errors import HydronavError
from smoother.estimate import Estimate, format_trajectory_csv
from smoother.evaluation.alignment import umeyama, umeyama_yaw
from smoother.evaluation.reference import (
    SurveyedPath,
    TimedReference,
    find_truth_beside,
    load_reference,
    resolve_reference,
)
from smoother.rotations import quat_wxyz_to_R, rpy_to_R
from smoother.simulate.truth_io import truth_csv_columns
from smoother.tum import write_tum
from tests.report.trajectories import lawnmower, stamps, yaw_quaternions


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_umeyama_recovers_a_known_se3_transform(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p_est = rng.normal(0.0, 20.0, size=(200, 3))
    R = rpy_to_R(*rng.uniform(-np.pi / 2, np.pi / 2, size=3))
    t = rng.normal(0.0, 10.0, size=3)
    tf = umeyama(p_est, p_est @ R.T + t)
    assert tf.R_ref_est == pytest.approx(R, abs=1e-10)
    assert tf.t_ref == pytest.approx(t, abs=1e-9)
    assert np.linalg.det(tf.R_ref_est) == pytest.approx(1.0)


def test_umeyama_with_noise_is_close_and_beats_perturbed_transforms() -> None:
    rng = np.random.default_rng(7)
    p_est = rng.normal(0.0, 20.0, size=(500, 3))
    R, t = rpy_to_R(0.1, -0.2, 2.0), np.array([1.0, 2.0, 3.0])
    p_ref = p_est @ R.T + t + rng.normal(0.0, 0.1, size=p_est.shape)
    tf = umeyama(p_est, p_ref)
    assert np.rad2deg(np.arccos((np.trace(tf.R_ref_est.T @ R) - 1) / 2)) < 0.05
    assert np.linalg.norm(tf.t_ref - t) < 0.03
    cost = np.sum((tf.points(p_est) - p_ref) ** 2)
    for delta in (rpy_to_R(0.001, 0, 0), rpy_to_R(0, 0, 0.001)):
        assert cost < np.sum((p_est @ (delta @ tf.R_ref_est).T + tf.t_ref - p_ref) ** 2)


def test_umeyama_yaw_recovers_heading_and_translation_only() -> None:
    t_ns = stamps(300.0, 5.0)
    p_est, _, _ = lawnmower(t_ns)
    R = rpy_to_R(0.0, 0.0, np.deg2rad(-37.0))
    t = np.array([-4.0, 9.0, 1.5])
    tf = umeyama_yaw(p_est, p_est @ R.T + t)
    assert tf.R_ref_est == pytest.approx(R, abs=1e-10)
    assert tf.t_ref == pytest.approx(t, abs=1e-9)
    assert tf.as_dict()["yaw_deg"] == pytest.approx(-37.0)


def test_transform_applies_to_attitudes_and_covariances() -> None:
    R = rpy_to_R(0.2, 0.1, -0.4)
    tf = umeyama(np.eye(3) * 5 + 1, (np.eye(3) * 5 + 1) @ R.T)
    q = quaternions.normalize(np.array([[0.9, 0.1, -0.2, 0.3]]))
    assert quat_wxyz_to_R(tf.attitudes(q)[0]) == pytest.approx(R @ quat_wxyz_to_R(q[0]))
    cov = np.diag([1.0, 2.0, 3.0])[None]
    assert tf.covariances(cov)[0] == pytest.approx(R @ cov[0] @ R.T)


def test_too_few_matched_points_is_an_error() -> None:
    with pytest.raises(HydronavError, match="overlap"):
        umeyama(np.zeros((2, 3)), np.zeros((2, 3)))


def test_tum_reference_with_velocity_by_differences(tmp_path: Path) -> None:
    t_ns = stamps(200.0, 20.0)
    p, v, heading = lawnmower(t_ns)
    write_tum(tmp_path / "ref.tum", t_ns, p, yaw_quaternions(heading))
    ref = load_reference(tmp_path / "ref.tum")
    assert isinstance(ref, TimedReference)
    assert not ref.velocity_measured
    assert ref.c_n is None
    assert np.array_equal(ref.t_ns, t_ns)
    assert np.max(np.abs(ref.v_n - v)[5:-5]) < 2e-3  # central differences of 1e-6 m positions


def _write_truth_csv(path: Path, t_ns: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A truth.csv with the simulator's columns (thruster forces included)."""
    n = t_ns.shape[0]
    q = yaw_quaternions(np.linspace(0, 1, n))
    c = np.tile([0.2, 0.1, 0.0], (n, 1))
    zeros = np.zeros((n, 3))
    header = truth_csv_columns(("port", "stbd"))
    values = np.hstack([p, q, v, v, zeros, c, np.ones((n, 2))])
    rows = [
        ",".join([str(int(t))] + [repr(float(x)) for x in row])
        for t, row in zip(t_ns, values, strict=True)
    ]
    path.write_text(",".join(header) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")
    return q


def test_truth_csv_beside_truth_tum_gives_velocity_and_current(tmp_path: Path) -> None:
    t_ns = stamps(50.0, 10.0)
    p, v, heading = lawnmower(t_ns)
    write_tum(tmp_path / "truth.tum", t_ns, p, yaw_quaternions(heading))
    q = _write_truth_csv(tmp_path / "truth.csv", t_ns, p, v)
    ref = load_reference(tmp_path / "truth.tum")
    assert isinstance(ref, TimedReference)
    assert ref.velocity_measured
    assert ref.v_n == pytest.approx(v)
    assert ref.q_nb_wxyz == pytest.approx(q)
    assert ref.c_n is not None
    assert ref.c_n[0] == pytest.approx([0.2, 0.1, 0.0])
    assert "truth.csv" in ref.description


def test_an_estimate_trajectory_csv_is_a_timed_reference(tmp_path: Path) -> None:
    t_ns = stamps(30.0, 10.0)
    p, v, heading = lawnmower(t_ns)
    n = t_ns.shape[0]
    cov = np.tile(np.eye(3) * 0.01, (n, 1, 1))
    estimate = Estimate(
        estimator="isam2",
        t_ns=t_ns,
        p_n=p,
        q_nb_wxyz=yaw_quaternions(heading),
        v_n=v,
        v_b=v,
        cov_p_n=cov,
        cov_v_n=cov,
        cov_theta_b=cov,
        c_n=np.tile([0.1, 0.2, 0.0], (n, 1)),
        cov_c_n=cov,
    )
    (tmp_path / "trajectory.csv").write_text(format_trajectory_csv(estimate), encoding="utf-8")
    ref = load_reference(tmp_path / "trajectory.csv")
    assert isinstance(ref, TimedReference)
    assert ref.p_n == pytest.approx(p, abs=1e-6)
    assert ref.q_nb_wxyz == pytest.approx(yaw_quaternions(heading), abs=1e-8)
    assert ref.velocity_measured
    assert ref.c_n is not None
    assert ref.c_n[0] == pytest.approx([0.1, 0.2, 0.0])


def test_find_truth_beside_a_bag_file_or_folder(tmp_path: Path) -> None:
    bag = tmp_path / "mission.bag"
    bag.write_bytes(b"")
    assert find_truth_beside([bag]) is None
    (tmp_path / "truth.tum").write_text("", encoding="utf-8")
    assert find_truth_beside([bag]) == tmp_path / "truth.tum"
    folder = tmp_path / "mission"
    folder.mkdir()
    assert find_truth_beside([folder]) == tmp_path / "truth.tum"


def test_surveyed_path_csv_with_and_without_header(tmp_path: Path) -> None:
    (tmp_path / "cable.csv").write_text("# surveyed cable\nnorth,east\n0,0\n45,-40\n")
    ref = load_reference(tmp_path / "cable.csv")
    assert isinstance(ref, SurveyedPath)
    assert not ref.has_down
    (tmp_path / "cable3.csv").write_text("0,0,3\n10,0,3.5\n20,1,4\n")
    ref3 = load_reference(tmp_path / "cable3.csv")
    assert isinstance(ref3, SurveyedPath)
    assert ref3.has_down
    assert ref3.points_n.shape == (3, 3)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("a.csv", "x,y\n1,2\n3,4\n", "north,east"),
        ("b.csv", "1,2,3,4\n5,6,7,8\n", "2 or 3 columns"),
        ("c.csv", "north,east\n1,2\n", "at least two"),
        ("d.csv", "north,east\n1,abc\n3,4\n", "other than numbers"),
        ("e.txt", "1 2\n", "unknown kind"),
        ("f.tum", "1.0 0 0 0 0 0 0 1\n", "at least two"),
    ],
)
def test_bad_reference_files_give_one_line_errors(
    tmp_path: Path, name: str, text: str, match: str
) -> None:
    (tmp_path / name).write_text(text, encoding="utf-8")
    with pytest.raises(HydronavError, match=match) as info:
        load_reference(tmp_path / name)
    assert "\n" not in str(info.value)
    assert name in str(info.value)


def test_missing_reference_file(tmp_path: Path) -> None:
    with pytest.raises(HydronavError, match="no such file"):
        load_reference(tmp_path / "nope.tum")


def test_resolve_reference_prefers_the_given_file_then_the_truth_beside(tmp_path: Path) -> None:
    t_ns = stamps(20.0, 10.0)
    p, _, heading = lawnmower(t_ns)
    write_tum(tmp_path / "truth.tum", t_ns, p, yaw_quaternions(heading))
    write_tum(tmp_path / "other.tum", t_ns, p + 1.0, yaw_quaternions(heading))
    bag = tmp_path / "mission"
    bag.mkdir()
    reference, note = resolve_reference(None, [bag])
    assert isinstance(reference, TimedReference)
    assert note is not None
    assert note.startswith("simulator truth found beside the bag")
    reference, note = resolve_reference(tmp_path / "other.tum", [bag])
    assert isinstance(reference, TimedReference)
    assert reference.p_n[0] == pytest.approx(p[0] + 1.0)
    assert note is not None
    assert "given with --reference" in note
    assert resolve_reference(None, [tmp_path / "elsewhere" / "mission.bag"]) == (None, None)


def test_reference_from_an_in_memory_simulation() -> None:
    from smoother.simulate import run_scenario

    sim = run_scenario("lake-transect", seed=0, duration_s=20.0, perfect_sensors=True)
    reference = TimedReference.from_truth(sim.truth)
    assert reference.velocity_measured
    assert np.array_equal(reference.t_ns, sim.truth.t_ns)
    at_dvl = reference.sample(sim.truth.t_ns[::50])
    assert at_dvl.p_n == pytest.approx(sim.truth.p_n[::50])
    assert at_dvl.c_n is not None
