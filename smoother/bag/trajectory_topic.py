"""A trajectory recorded in the bag: a DVL's own dead reckoning, or a pose topic.

``hydronav compare --reference-topic TOPIC`` shows what the vehicle already had next
to the estimators. Types:

- ``dvl_msgs/msg/DVLDR`` (Water Linked's driver): ``position`` (m) of the DVL from the
  point its dead reckoning was reset, and ``roll``, ``pitch``, ``yaw`` (deg), both in
  the DVL's own NED/FRD convention;
- ``geometry_msgs/msg/PoseStamped``, ``PoseWithCovarianceStamped``: a pose of the body
  in ENU/FLU (REP-103).

Stamps are the header stamps (the log time where a header stamp is zero), sorted,
duplicates dropped. :class:`TopicTrajectory` holds the source frame's position and
orientation in NED; :mod:`smoother.pipeline.topic_run` turns it into a run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from smoother.bag.adapters.orientation import euler_to_quat_wxyz
from smoother.bag.decoders import FieldDecoder, has_header
from smoother.bag.reader import open_bags
from smoother.bag.selective import selected_messages
from smoother.errors import BagError
from smoother.quaternions import multiply, normalize
from smoother.rotations import R_FLU_FRD, R_NED_ENU, R_to_quat_wxyz, xyzw_to_wxyz

FloatArray = NDArray[np.float64]
Int64Array = NDArray[np.int64]

DVL_DR_TYPE = "dvl_msgs/msg/DVLDR"
_POSE = ("position.x", "position.y", "position.z")
_QUATERNION = ("orientation.x", "orientation.y", "orientation.z", "orientation.w")
#: The fields read per type: position (3), then the orientation.
TRAJECTORY_TYPES: dict[str, tuple[str, ...]] = {
    DVL_DR_TYPE: ("position.x", "position.y", "position.z", "roll", "pitch", "yaw"),
    "geometry_msgs/msg/PoseStamped": tuple(f"pose.{p}" for p in (*_POSE, *_QUATERNION)),
    "geometry_msgs/msg/PoseWithCovarianceStamped": tuple(
        f"pose.pose.{p}" for p in (*_POSE, *_QUATERNION)
    ),
}


@dataclass(frozen=True)
class TopicTrajectory:
    """A recorded trajectory: stamps (ns), the source frame's NED position (m) and
    orientation ``q_ns_wxyz``; ``of_dvl``: the source frame is the DVL (a dead
    reckoning), else the body."""

    topic: str
    msgtype: str
    t_ns: Int64Array
    p_n: FloatArray
    q_ns_wxyz: FloatArray
    of_dvl: bool

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


def read_trajectory_topic(
    paths: Sequence[Path], topic: str, *, msg_dir: Path | None = None
) -> TopicTrajectory:
    """The trajectory of ``topic`` in the bags ``paths`` (module docstring); BagError when the
    topic is missing, of another type or empty."""
    with open_bags([Path(p) for p in paths], msg_dir=msg_dir) as bags:
        connections = bags.connections(topic)
        if not connections:
            usable = [t for t, i in bags.topics().items() if i.msgtype in TRAJECTORY_TYPES]
            raise BagError(
                f"{bags.label}: --reference-topic {topic} is not in the bag"
                + (f"; trajectory topics there: {', '.join(usable)}" if usable else "")
            )
        msgtype = connections[0].msgtype
        if msgtype not in TRAJECTORY_TYPES:
            raise BagError(
                f"{bags.label}: --reference-topic {topic} is {msgtype}: give a topic of "
                f"{', '.join(TRAJECTORY_TYPES)}"
            )
        store = bags.typestore
        deserialize = store.deserialize_cdr if bags.is_ros2 else store.deserialize_ros1
        decoder = FieldDecoder(
            topic,
            partial(deserialize, typename=msgtype),
            TRAJECTORY_TYPES[msgtype],
            header=has_header(store, msgtype),
        )
        for _, log_ns, raw in selected_messages(bags, list(connections)):
            decoder.feed(log_ns, raw)
        decoded = decoder.finish()
        label = bags.label
    if len(decoded) == 0:
        raise BagError(f"{label}: --reference-topic {topic} has no messages")
    t = decoded.log_ns if decoded.header_ns is None else decoded.header_ns
    t = np.where(t > 0, t, decoded.log_ns)
    order = np.argsort(t, kind="stable")
    t, values = t[order], decoded.values[order]
    unique = np.concatenate([[True], np.diff(t) > 0])
    t, values = t[unique], values[unique]
    if msgtype == DVL_DR_TYPE:
        p_n = values[:, 0:3]
        q = euler_to_quat_wxyz(np.radians(values[:, 3:6]))
    else:
        p_n = values[:, 0:3] @ R_NED_ENU.T
        q_enu = normalize(xyzw_to_wxyz(values[:, 3:7]))
        q = multiply(multiply(R_to_quat_wxyz(R_NED_ENU), q_enu), R_to_quat_wxyz(R_FLU_FRD))
    return TopicTrajectory(
        topic=topic,
        msgtype=msgtype,
        t_ns=t.astype(np.int64),
        p_n=np.asarray(p_n, dtype=np.float64),
        q_ns_wxyz=q,
        of_dvl=msgtype == DVL_DR_TYPE,
    )
