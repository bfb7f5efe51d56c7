"""Property-based checks of the input edge (hypothesis, derandomised so CI sees the same
examples every run): arbitrary bytes as a bag, arbitrary sensor values in a well-formed
bag, arbitrary TOML values in a configuration, one arbitrary stamp at either end of a
stream. Each ends in a result or one :class:`~smoother.errors.HydronavError`, never
another exception."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smoother.bag import read_mission
from smoother.bag.decoders import Decoded
from smoother.bag.findings import Findings
from smoother.bag.framing import MCAP_MAGIC, ROS1_MAGIC
from smoother.bag.timebase import CLOCK_STEP_NS, resolve_time
from smoother.config.loader import config_from_dict, config_to_toml_dict
from smoother.config.model import TopicSpec
from smoother.errors import HydronavError
from tests.bag.bagkit import (
    Message,
    MessageMaker,
    bag_path,
    config_with,
    nav_mission,
    stamp_of,
    write_bag,
)

PROFILE = settings(
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

#: Numbers a damaged message or a hostile file can hold.
NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300, 5e-324, 32.768, -32.768]),
)


def _read_or_known_error(paths: list[Path]) -> None:
    try:
        read_mission(paths, config_with())
    except HydronavError as err:
        assert "\n" not in str(err)


@settings(PROFILE, max_examples=60)
@given(
    head=st.sampled_from([b"", MCAP_MAGIC, ROS1_MAGIC, b"SQLite format 3\x00"]),
    body=st.binary(max_size=2048),
    kind=st.sampled_from(["ros1", "mcap", "sqlite3"]),
)
def test_arbitrary_bytes_as_a_bag(tmp_path_factory, head, body, kind):
    folder = tmp_path_factory.mktemp("bytes")
    if kind == "ros1":
        path = folder / "mission.bag"
        path.write_bytes(head + body)
    else:
        suffix = ".mcap" if kind == "mcap" else ".db3"
        path = write_bag(bag_path(folder, kind), kind, [])
        storage = next(p for p in path.iterdir() if p.suffix == suffix)
        storage.write_bytes(head + body)
    _read_or_known_error([path])


def _with_values(maker: MessageMaker, message: Message, value: float) -> Message:
    if message.topic not in ("/imu/data", "/imu/mag", "/dvl/twist"):
        return message
    t = stamp_of(message)
    if message.topic == "/imu/data":
        msg = maker.imu(t, (value, 0.0, 0.0), (0.0, 0.0, -9.81 if math.isnan(value) else value))
    elif message.topic == "/imu/mag":
        msg = maker.mag(t, (value, 2e-5, 4e-5))
    else:
        msg = maker.twist_cov(t, (value, 0.0, 0.0), np.full((3, 3), value))
    return Message(message.topic, message.msgtype, message.log_ns, msg)


@pytest.fixture(scope="module")
def short_messages() -> dict[str, tuple[MessageMaker, list[Message]]]:
    out = {}
    for fmt in ("ros1", "mcap"):
        maker = MessageMaker(fmt)
        out[fmt] = (maker, nav_mission(maker, duration_s=1.0)[0])
    return out


@settings(PROFILE, max_examples=30)
@given(
    fmt=st.sampled_from(["ros1", "mcap"]),
    values=st.lists(NUMBERS, min_size=1, max_size=6),
    every=st.integers(min_value=1, max_value=50),
)
def test_arbitrary_sensor_values(tmp_path_factory, short_messages, fmt, values, every):
    maker, messages = short_messages[fmt]
    damaged = [
        _with_values(maker, m, values[k % len(values)]) if k % every == 0 else m
        for k, m in enumerate(messages)
    ]
    folder = tmp_path_factory.mktemp("values")
    path = write_bag(bag_path(folder, fmt), fmt, damaged)
    try:
        mission = read_mission([path], config_with())
    except HydronavError as err:
        assert "\n" not in str(err)
        return
    for stream in (mission.data.imu, mission.data.mag, mission.data.depth):
        if stream is not None:
            for field in dataclasses.fields(stream):
                assert np.all(np.isfinite(getattr(stream, field.name))), field.name


TOML_VALUES = st.one_of(
    NUMBERS,
    st.integers(min_value=-(10**400), max_value=10**400),
    st.booleans(),
    st.text(max_size=8),
    st.lists(NUMBERS, max_size=4),
    st.dictionaries(st.sampled_from(["value", "unit", "sigma", "density"]), NUMBERS, max_size=3),
)
KEYS = [
    "vehicle.mass",
    "vehicle.gravity",
    "vehicle.inertia_cg",
    "sensors.imu.rate_hz",
    "sensors.imu.gyro_noise",
    "sensors.dvl.beam_count",
    "sensors.dvl.beam_tilt_deg",
    "sensors.depth.water_density",
    "limits.angular_rate",
    "limits.depth_m",
    "limits.thruster_input",
    "smoother.lag_s",
    "ekf.max_step_s",
]


@settings(PROFILE, max_examples=150)
@given(key=st.sampled_from(KEYS), value=TOML_VALUES)
def test_arbitrary_configuration_values(key, value: Any):
    document = config_to_toml_dict(config_with())
    *parents, name = key.split(".")
    table = document
    for parent in parents:
        table = table.setdefault(parent, {})
    table[name] = value
    try:
        config_from_dict(document, source="hostile.toml")
    except HydronavError as err:
        assert "\n" not in str(err) and len(str(err)) < 400


@settings(PROFILE, max_examples=150)
@given(
    stamp=st.integers(min_value=1, max_value=2**63 - 1),
    at_end=st.booleans(),
    log=st.booleans(),
)
def test_one_arbitrary_stamp_at_either_end_never_stretches_the_stream(stamp, at_end, log):
    """A 10 s, 10 Hz stream with one stamp (header, or log time with ``stamp = "log"``)
    replaced by anything: the resolved times span at most the stream plus a clock step."""
    n = 100
    t = 1_700_000_000 * 10**9 + np.arange(n, dtype=np.int64) * 100_000_000
    header, log_ns = t.copy(), t + 3_000_000
    k = n - 1 if at_end else 0
    (log_ns if log else header)[k] = stamp
    order = np.argsort(log_ns, kind="stable")
    decoded = Decoded(log_ns[order], header[order], np.zeros((n, 1)))
    spec = TopicSpec(role="depth", topic="/depth", options={"stamp": "log"} if log else {})
    timing = resolve_time(decoded, spec, Findings(), topic="/depth", reference_latency_ns=None)
    span = int(timing.t_ns.max() - timing.t_ns.min())
    assert span <= int(t[-1] - t[0]) + CLOCK_STEP_NS + 3_000_000
