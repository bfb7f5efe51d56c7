"""A recorded trajectory as one more run of ``hydronav compare`` (``--reference-topic``).

The trajectory of :func:`smoother.bag.trajectory_topic.read_trajectory_topic` becomes
an :class:`~smoother.estimate.Estimate` of the body, in the estimators' frame:

- a DVL's dead reckoning gives the DVL's pose: ``R_nb = R_nd R_b_dvl^T`` and
  ``p_n = p_dvl - R_nb t_b_dvl`` with the configured mounting;
- the horizontal origin is its first pose (the estimators' too), and down is moved
  so that its first point is at the body's depth from the first depth sample
  (a dead reckoning starts at 0);
- velocities are central differences of the positions; covariances are unknown
  (NaN): the run is judged by its error, not its sigmas.
"""

from __future__ import annotations

import numpy as np

from smoother.bag.trajectory_topic import TopicTrajectory
from smoother.config.model import Config
from smoother.estimate import Estimate
from smoother.quaternions import multiply, to_rotation_matrices
from smoother.rotations import R_to_quat_wxyz
from smoother.streams import SensorData


def topic_label(trajectory: TopicTrajectory) -> str:
    """The run's label: ``dvl-dead-reckoning`` or ``topic`` and the topic's name."""
    if trajectory.of_dvl:
        return "dvl-dead-reckoning"
    return "topic" + trajectory.topic.replace("/", "-")


def topic_estimate(trajectory: TopicTrajectory, data: SensorData, config: Config) -> Estimate:
    """The body trajectory of ``trajectory`` (module docstring)."""
    q_ns = trajectory.q_ns_wxyz
    p_s = trajectory.p_n
    dvl = config.sensors.dvl
    if trajectory.of_dvl and dvl is not None:
        q_nb = multiply(q_ns, R_to_quat_wxyz(dvl.mounting.R_b_s.T))
        R_nb = to_rotation_matrices(q_nb)
        p_n = p_s - R_nb @ dvl.mounting.t_b_s
    else:
        q_nb, R_nb, p_n = q_ns, to_rotation_matrices(q_ns), p_s.copy()
    p_n = p_n - np.array([p_n[0, 0], p_n[0, 1], 0.0])
    depth = config.sensors.depth
    if data.depth is not None and len(data.depth) and depth is not None:
        row = min(int(np.searchsorted(data.depth.t_ns, trajectory.t_ns[0])), len(data.depth) - 1)
        body_depth = float(data.depth.depth[row]) - float((R_nb[0] @ depth.mounting.t_b_s)[2])
        p_n[:, 2] += body_depth - p_n[0, 2]
    t_s = (trajectory.t_ns - trajectory.t_ns[0]) * 1e-9
    v_n = (
        np.stack([np.gradient(p_n[:, i], t_s) for i in range(3)], axis=1)
        if len(t_s) > 1
        else (np.zeros_like(p_n))
    )
    unknown = np.full((len(trajectory), 3, 3), np.nan)
    return Estimate(
        estimator=topic_label(trajectory),
        t_ns=trajectory.t_ns,
        p_n=p_n,
        q_nb_wxyz=q_nb,
        v_n=v_n,
        v_b=np.einsum("nji,nj->ni", R_nb, v_n),
        cov_p_n=unknown,
        cov_v_n=unknown.copy(),
        cov_theta_b=unknown.copy(),
        summary={"source": f"topic {trajectory.topic} ({trajectory.msgtype})"},
    )
