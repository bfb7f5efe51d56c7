"""The result type: validation, decimation, trajectory files and summary JSON."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from smoother.estimate import (
    CSV_COLUMNS,
    Estimate,
    EstimatorOptions,
    InnovationLog,
    InnovationStatus,
    decimation_mask,
    read_trajectory_csv,
    write_summary,
    write_trajectory,
)
from smoother.rotations import R_to_quat_wxyz, rpy_to_R
from smoother.tum import read_tum


def _estimate(n: int = 50, *, current: bool = False) -> Estimate:
    rng = np.random.default_rng(0)
    t_ns = 1_700_000_000_000_000_000 + np.arange(n, dtype=np.int64) * 20_000_000
    q = np.array([R_to_quat_wxyz(rpy_to_R(0.0, 0.0, 0.01 * k)) for k in range(n)])
    sig = rng.uniform(0.1, 1.0, (n, 3))
    cov = np.einsum("ni,ij->nij", sig**2, np.eye(3))
    return Estimate(
        estimator="test",
        t_ns=t_ns,
        p_n=np.cumsum(rng.standard_normal((n, 3)), axis=0),
        q_nb_wxyz=q,
        v_n=rng.standard_normal((n, 3)),
        v_b=rng.standard_normal((n, 3)),
        cov_p_n=cov,
        cov_v_n=2 * cov,
        cov_theta_b=0.01 * cov,
        c_n=rng.standard_normal((n, 3)) if current else None,
        cov_c_n=0.5 * cov if current else None,
        innovations={
            "dvl": InnovationLog(
                sensor="dvl",
                t_ns=t_ns,
                innovation=np.zeros((n, 3)),
                sigma=np.ones((n, 3)),
                nis=np.ones(n),
                status=np.full(n, int(InnovationStatus.FUSED), dtype=np.int8),
                nis_dof=3,
            )
        },
        summary={"note": "x"},
    )


@pytest.mark.parametrize("current", [False, True])
def test_csv_and_tum_round_trip(tmp_path: Path, current: bool) -> None:
    estimate = _estimate(current=current)
    write_trajectory(tmp_path, estimate)
    back = read_trajectory_csv(tmp_path / "trajectory.csv")
    np.testing.assert_array_equal(back.t_ns, estimate.t_ns)
    for name in ("p_n", "q_nb_wxyz", "v_n", "v_b"):
        np.testing.assert_allclose(
            getattr(back, name), getattr(estimate, name), rtol=1e-8, atol=1e-9
        )
    np.testing.assert_allclose(back.sigma_p_n, estimate.sigma_p_n, rtol=1e-8)
    np.testing.assert_allclose(back.sigma_theta_b, estimate.sigma_theta_b, rtol=1e-8)
    assert (back.c_n is not None) == current
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert tuple(header[: len(CSV_COLUMNS)]) == CSV_COLUMNS
    assert all("[" in name for name in header[1:] if not name.startswith("q_nb"))
    tum = read_tum(tmp_path / "trajectory.tum")
    np.testing.assert_array_equal(tum.t_ns, estimate.t_ns)
    np.testing.assert_allclose(tum.p_n, estimate.p_n, atol=1e-6)
    np.testing.assert_allclose(tum.q_nb_wxyz, estimate.q_nb_wxyz, atol=1e-9)


def test_decimation() -> None:
    t = np.array([0, 30, 60, 99, 100, 130, 199, 250, 251], dtype=np.int64) * 1_000_000
    mask = decimation_mask(t, 10.0)
    assert t[mask].tolist() == [0, 100_000_000, 250_000_000, 251_000_000]
    estimate = _estimate(50)  # 50 Hz
    ten_hz = estimate.decimated(10.0)
    assert len(ten_hz) == 11 and ten_hz.t_ns[-1] == estimate.t_ns[-1]
    assert ten_hz.innovations["dvl"].t_ns.shape[0] == 50


def test_validation() -> None:
    estimate = _estimate(5)
    with pytest.raises(ValueError, match="p_n"):
        Estimate(**{**vars(estimate), "p_n": np.zeros((4, 3))})
    with pytest.raises(ValueError, match="c_n"):
        Estimate(**{**vars(estimate), "c_n": np.zeros((5, 3))})
    with pytest.raises(ValueError, match="increasing"):
        Estimate(**{**vars(estimate), "t_ns": estimate.t_ns[::-1].copy()})


def test_summary_json_is_safe(tmp_path: Path) -> None:
    options = EstimatorOptions(dvl_outages_s=((1.0, 2.0),)).to_json()
    write_summary(
        tmp_path,
        {"a": np.float64(1.5), "b": np.arange(3), "c": float("nan"), "d": Path("/x"), "o": options},
    )
    loaded = json.loads((tmp_path / "summary.json").read_text())
    assert loaded == {"a": 1.5, "b": [0, 1, 2], "c": None, "d": "/x", "o": options}
    assert loaded["o"]["dvl_outages_s"] == [[1.0, 2.0]]


def test_metrics_helpers() -> None:
    estimate = _estimate(20)
    steps = np.diff(estimate.p_n[:, :2], axis=0)
    assert estimate.distance_travelled_m() == pytest.approx(np.sum(np.hypot(*steps.T)))
    last = estimate.cov_p_n[-1]
    assert estimate.final_horizontal_sigma_m() == pytest.approx(np.sqrt(last[0, 0] + last[1, 1]))
    counts = estimate.innovations["dvl"].counts()
    assert counts == {"fused": 20, "gated": 0, "invalid": 0, "monitored": 0}


def test_estimator_files_must_be_plain_new_names() -> None:
    estimate = _estimate(5)
    with pytest.raises(ValueError, match="plain file name"):
        Estimate(**{**vars(estimate), "files": {"trajectory.csv": "x"}})
    with pytest.raises(ValueError, match="plain file name"):
        Estimate(**{**vars(estimate), "files": {"../escape.txt": "x"}})
