"""A corpus of damaged bags, hostile configurations and bad output paths, made on the fly.

Each :class:`Case` builds its inputs in a folder (bags written by
:mod:`tests.bag.bagkit` or the simulator, then damaged the way the failures of
the bad-input study were: no binary is committed), names the ``hydronav``
command to run and the outcome it must have: status 0 with finite results and
the repairs reported, or status 1 with one line containing ``contains``. The
number in a case's name is the failure class of docs/robustness.md it covers.
"""

from __future__ import annotations

import sqlite3
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from smoother.config.loader import config_to_toml_dict
from smoother.simulate.bagwriter import BagFormat
from smoother.simulate.recording import write_mission
from tests.bag.bagkit import (
    NS,
    Message,
    MessageMaker,
    bag_path,
    config_with,
    nav_mission,
    restamped,
    stamp_of,
    write_bag,
)
from tests.fuzz.kit import Status, data_file

#: Nine days and 290 days: the stretched missions of the study.
DAYS_NS = 86_400 * NS


@dataclass(frozen=True)
class Prepared:
    """A case's command line and the folder a reconstruct writes (None for other commands)."""

    args: list[str]
    output: Path | None = None


@dataclass(frozen=True)
class Case:
    """One corpus entry: ``name`` (``cN-...``, N its failure class), what it is, the expected
    status and a substring of the error line (or of stdout/stderr for status 0)."""

    name: str
    what: str
    expect: Status
    contains: str
    build: Callable[[Path], Prepared]


def write_config(folder: Path, *, edit: Callable[[dict[str, Any]], None] | None = None) -> Path:
    """The test configuration (bagkit's topics) as TOML, optionally edited."""
    document = config_to_toml_dict(config_with())
    if edit is not None:
        edit(document)
    path = folder / "mission.toml"
    path.write_text(tomli_w.dumps(document))
    return path


def _messages(fmt: str, duration_s: float = 3.0) -> tuple[MessageMaker, list[Message]]:
    maker = MessageMaker(fmt)
    messages, _ = nav_mission(maker, duration_s=duration_s)
    return maker, messages


def _reconstruct(bag: Path, config: Path, folder: Path, estimator: str) -> Prepared:
    out = folder / "out"
    args = ["reconstruct", str(bag), "--config", str(config), "--estimator", estimator]
    return Prepared([*args, "--no-report", "-q", "-o", str(out)], out)


def _inspect(bag: Path, config: Path) -> Prepared:
    return Prepared(["inspect", str(bag), "--config", str(config), "--json"])


def _bag(folder: Path, fmt: str, messages: list[Message]) -> Path:
    return write_bag(bag_path(folder, fmt), fmt, messages)


def _mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """``(offset, op, length)`` of the top-level records of an MCAP file."""
    records, at = [], 8
    while at + 9 <= len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, at)
        records.append((at, op, length))
        if op == 0x02:
            break
        at += 9 + length
    return records


def _patch(path: Path, edit: Callable[[bytearray], None]) -> None:
    data = bytearray(path.read_bytes())
    edit(data)
    path.write_bytes(bytes(data))


# --- class 1: opening a damaged bag ------------------------------------------------------


def _mcap_record_length(folder: Path) -> Prepared:
    bag = _bag(folder, "mcap", _messages("mcap")[1])
    storage = data_file(bag)

    def edit(data: bytearray) -> None:
        at = next(o for o, op, _ in _mcap_records(bytes(data)) if op == 0x06)
        struct.pack_into("<Q", data, at + 1, 2**62)  # a chunk of 4 EiB

    _patch(storage, edit)
    return _inspect(bag, write_config(folder))


def _mcap_summary_length(folder: Path) -> Prepared:
    bag = _bag(folder, "mcap", _messages("mcap")[1])
    storage = data_file(bag)

    def edit(data: bytearray) -> None:
        (summary_at,) = struct.unpack_from("<Q", data, len(data) - 37 + 9)
        struct.pack_into("<Q", data, summary_at + 1, 2**64 - 2)  # beyond any index

    _patch(storage, edit)
    return _inspect(bag, write_config(folder))


def _ros1_index_record(folder: Path) -> Prepared:
    bag = _bag(folder, "ros1", _messages("ros1")[1])

    def edit(data: bytearray) -> None:
        index_at = data.index(b"index_pos=") + len(b"index_pos=")
        (index_pos,) = struct.unpack_from("<Q", data, index_at)
        struct.pack_into("<I", data, index_pos, 0xFFFFFFF0)  # a 4 GiB record header

    _patch(bag, edit)
    return _inspect(bag, write_config(folder))


# --- class 2: reading messages ------------------------------------------------------------


def _sqlite3_cut(folder: Path) -> Prepared:
    summary = write_mission(
        folder / "sim", "lake-transect", seed=2, duration_s=20.0, bag_format=BagFormat.ROS2_SQLITE3
    )
    storage = data_file(summary.bag)
    data = storage.read_bytes()
    storage.write_bytes(data[: int(len(data) * 0.999)])
    return _reconstruct(summary.bag, summary.folder / "config.toml", folder, "ekf-kinematic")


def _mcap_zstd_chunk(folder: Path) -> Prepared:
    summary = write_mission(
        folder / "sim", "lake-transect", seed=2, duration_s=3.0, bag_format=BagFormat.ROS2_MCAP
    )
    storage = data_file(summary.bag)

    def edit(data: bytearray) -> None:
        at, _, length = next(r for r in _mcap_records(bytes(data)) if r[1] == 0x06)
        middle = at + 9 + length // 2
        data[middle : middle + 16] = bytes(16)

    _patch(storage, edit)
    config = summary.folder / "config.toml"
    return _reconstruct(summary.bag, config, folder, "ekf-kinematic")


# --- class 3: huge but finite sensor values --------------------------------------------------


def _huge_values(fmt: str, estimator: str) -> Callable[[Path], Prepared]:
    def build(folder: Path) -> Prepared:
        maker, messages = _messages(fmt)
        out: list[Message] = []
        for k, message in enumerate(messages):
            m = message
            if k % 37 == 5 and m.topic == "/imu/data":
                t = stamp_of(m)
                m = Message(
                    m.topic, m.msgtype, m.log_ns, maker.imu(t, (1e300, 0, 0), (0, 0, 1e250))
                )
            elif k % 37 == 6 and m.topic == "/imu/mag":
                m = Message(m.topic, m.msgtype, m.log_ns, maker.mag(stamp_of(m), (1e200, 0, 0)))
            elif k % 7 == 3 and m.topic == "/dvl/twist":
                cov = np.full((3, 3), 1e300)
                m = Message(
                    m.topic, m.msgtype, m.log_ns, maker.twist_cov(stamp_of(m), (1e300, 0, 0), cov)
                )
            out.append(m)
        return _reconstruct(_bag(folder, fmt, out), write_config(folder), folder, estimator)

    return build


# --- class 4: stamp outliers, damaged index times, pauses --------------------------------------


def _stamp_spike(
    topic: str, *, at_end: bool, shift_ns: int, command: str
) -> Callable[[Path], Prepared]:
    def build(folder: Path) -> Prepared:
        maker, messages = _messages("ros1")
        ours = [k for k, m in enumerate(messages) if m.topic == topic]
        k = ours[-1] if at_end else ours[0]
        messages[k] = restamped(maker, messages[k], stamp_of(messages[k]) + shift_ns)
        bag = _bag(folder, "ros1", messages)
        config = write_config(folder)
        if command == "inspect":
            return _inspect(bag, config)
        return _reconstruct(bag, config, folder, command)

    return build


def _log_time_spike(folder: Path) -> Prepared:
    _, messages = _messages("sqlite3")
    k = max(i for i, m in enumerate(messages) if m.topic == "/thrusters/input")
    last = messages[k]
    messages[k] = Message(last.topic, last.msgtype, last.log_ns + 290 * DAYS_NS, last.msg)
    bag = _bag(folder, "sqlite3", messages)
    return _reconstruct(bag, write_config(folder), folder, "ekf-kinematic")


def _mcap_index_log_time(folder: Path) -> Prepared:
    bag = _bag(folder, "mcap", _messages("mcap")[1])
    storage = data_file(bag)

    def edit(data: bytearray) -> None:
        at = next(o for o, op, _ in _mcap_records(bytes(data)) if op == 0x07)
        (log_ns,) = struct.unpack_from("<Q", data, at + 9 + 6)
        struct.pack_into("<Q", data, at + 9 + 6, log_ns + 54 * DAYS_NS)

    _patch(storage, edit)
    return _reconstruct(bag, write_config(folder), folder, "ekf-kinematic")


def _imu_pause(folder: Path) -> Prepared:
    _, messages = _messages("ros1", duration_s=4.0)
    stamps = sorted(stamp_of(m) for m in messages if m.topic == "/imu/data")
    cut = stamps[len(stamps) // 3]
    messages = [
        m
        for m in messages
        if not (m.topic == "/imu/data" and cut < stamp_of(m) < cut + 3 * NS // 2)
    ]
    bag = _bag(folder, "ros1", messages)
    return _reconstruct(bag, write_config(folder), folder, "ekf-kinematic")


# --- class 5: hostile configurations ----------------------------------------------------------


def _config_case(
    edit: Callable[[dict[str, Any]], None], *, raw: str | None = None
) -> Callable[[Path], Prepared]:
    def build(folder: Path) -> Prepared:
        config = write_config(folder, edit=edit)
        if raw is not None:
            config.write_text(config.read_text().replace("mass = 73.0", raw))
        return Prepared(["check-config", str(config)])

    return build


def _set(path: str, value: object) -> Callable[[dict[str, Any]], None]:
    def edit(document: dict[str, Any]) -> None:
        *parents, key = path.split(".")
        table = document
        for name in parents:
            table = table.setdefault(name, {})
        table[key] = value

    return edit


def _no_edit(document: dict[str, Any]) -> None:
    del document  # the raw text replacement does the damage


# --- class 6: output paths ---------------------------------------------------------------------


def _output(name: str) -> Callable[[Path], Prepared]:
    def build(folder: Path) -> Prepared:
        bag = _bag(folder, "ros1", _messages("ros1")[1])
        blocker = folder / "a-file"
        blocker.write_text("not a folder\n")
        out = folder / name if name != "parent-is-a-file" else blocker / "out"
        args = ["reconstruct", str(bag), "--config", str(write_config(folder))]
        return Prepared([*args, "--estimator", "ekf-kinematic", "-q", "-o", str(out)], out)

    return build


# --- class 7: too little data ------------------------------------------------------------------


def _one_per_topic(estimator: str) -> Callable[[Path], Prepared]:
    def build(folder: Path) -> Prepared:
        _, messages = _messages("ros1")
        first: dict[str, Message] = {}
        for m in messages:
            first.setdefault(m.topic, m)
        bag = _bag(folder, "ros1", list(first.values()))
        return _reconstruct(bag, write_config(folder), folder, estimator)

    return build


# --- class 8: wrong in a user's eyes -----------------------------------------------------------


def _dvl_all_invalid(folder: Path) -> Prepared:
    maker, messages = _messages("mcap")
    lost = (-32.768, -32.768, -32.768)
    messages = [
        Message(m.topic, m.msgtype, m.log_ns, maker.twist_cov(stamp_of(m), lost, np.eye(3) * 1e-4))
        if m.topic == "/dvl/twist"
        else m
        for m in messages
    ]
    return _reconstruct(
        _bag(folder, "mcap", messages), write_config(folder), folder, "ekf-kinematic"
    )


def _storage_missing(folder: Path) -> Prepared:
    bag = _bag(folder, "mcap", _messages("mcap")[1])
    data_file(bag).unlink()
    return _inspect(bag, write_config(folder))


def _zero_counts(folder: Path) -> Prepared:
    bag = _bag(folder, "sqlite3", _messages("sqlite3")[1])
    metadata = bag / "metadata.yaml"
    text = metadata.read_text()
    metadata.write_text(
        "\n".join(
            line.split(":")[0] + ": 0" if line.strip().startswith("message_count:") else line
            for line in text.splitlines()
        )
    )
    return _reconstruct(bag, write_config(folder), folder, "ekf-kinematic")


def _sqlite3_rows_deleted(folder: Path) -> Prepared:
    bag = _bag(folder, "sqlite3", _messages("sqlite3")[1])
    with sqlite3.connect(data_file(bag)) as db:
        db.execute("DELETE FROM messages")
    return _reconstruct(bag, write_config(folder), folder, "ekf-kinematic")


CASES: tuple[Case, ...] = (
    Case(
        "c1-mcap-chunk-length",
        "mcap chunk record claims 4 EiB",
        Status.ERROR,
        "claims",
        _mcap_record_length,
    ),
    Case(
        "c1-mcap-summary-length",
        "mcap summary record length 2^64-2",
        Status.ERROR,
        "claims",
        _mcap_summary_length,
    ),
    Case(
        "c1-ros1-index-record",
        "ROS 1 index record header of 4 GiB",
        Status.ERROR,
        "record header claims",
        _ros1_index_record,
    ),
    Case(
        "c2-sqlite3-cut",
        "sqlite3 bag cut to 99.9 % of its length",
        Status.ERROR,
        "sqlite3 database is damaged",
        _sqlite3_cut,
    ),
    Case(
        "c2-mcap-zstd-chunk",
        "16 zero bytes inside a zstd chunk",
        Status.ERROR,
        "the file is damaged",
        _mcap_zstd_chunk,
    ),
    Case(
        "c3-huge-values-ekf",
        "IMU 1e300 rad/s, magnetometer 1e200 T, DVL 1e300 m/s: EKF",
        Status.OK,
        "dropped",
        _huge_values("sqlite3", "ekf-kinematic"),
    ),
    Case(
        "c3-huge-values-smoother",
        "the same values: smoother",
        Status.OK,
        "dropped",
        _huge_values("mcap", "isam2"),
    ),
    Case(
        "c4-imu-stamp-end",
        "last IMU stamp 290 days late: EKF",
        Status.OK,
        "stamp_spike",
        _stamp_spike("/imu/data", at_end=True, shift_ns=290 * DAYS_NS, command="ekf-kinematic"),
    ),
    Case(
        "c4-dvl-stamp-start",
        "first DVL stamp 54 days early: smoother",
        Status.OK,
        "stamp_spike",
        _stamp_spike("/dvl/twist", at_end=False, shift_ns=-54 * DAYS_NS, command="isam2"),
    ),
    Case(
        "c4-inspect-stamp-end",
        "last depth stamp 290 days late: inspect",
        Status.OK,
        "stamp_spike",
        _stamp_spike("/pressure", at_end=True, shift_ns=290 * DAYS_NS, command="inspect"),
    ),
    Case(
        "c4-log-time-end",
        "last thruster log time 290 days late (stamp = log)",
        Status.OK,
        "stamp_spike",
        _log_time_spike,
    ),
    Case(
        "c4-mcap-index-log-time",
        "mcap message index log time 54 days off",
        Status.ERROR,
        "differs from the index",
        _mcap_index_log_time,
    ),
    Case("c4-imu-pause", "IMU pauses 1.5 s mid-mission", Status.ERROR, "gap of", _imu_pause),
    Case(
        "c5-mass-400-digits",
        "mass = 10^400",
        Status.ERROR,
        "vehicle.mass",
        _config_case(_no_edit, raw="mass = 1" + "0" * 400),
    ),
    Case(
        "c5-mass-5000-digits",
        "mass = 10^5000 (beyond Python's digit limit)",
        Status.ERROR,
        "out of range",
        _config_case(_no_edit, raw="mass = 1" + "0" * 5000),
    ),
    Case(
        "c5-mass-nan",
        "mass = nan",
        Status.ERROR,
        "vehicle.mass",
        _config_case(_no_edit, raw="mass = nan"),
    ),
    Case(
        "c5-beam-count-huge",
        "beam_count = 2^62",
        Status.ERROR,
        "beam_count",
        _config_case(_set("sensors.dvl.beam_count", 2**62)),
    ),
    Case(
        "c5-rate-string",
        'rate_hz = "fast"',
        Status.ERROR,
        "rate_hz",
        _config_case(_set("sensors.imu.rate_hz", "fast")),
    ),
    Case(
        "c5-limits-negative",
        "[limits] dvl_speed = -1 m/s",
        Status.ERROR,
        "dvl_speed",
        _config_case(_set("limits.dvl_speed", {"value": -1.0, "unit": "m/s"})),
    ),
    Case(
        "c5-limits-unknown-key",
        "[limits] typo",
        Status.ERROR,
        "unknown key",
        _config_case(_set("limits.dvl_sped", 1.0)),
    ),
    Case(
        "c6-output-name-300",
        "-o with a 300-character name",
        Status.ERROR,
        "File name too long",
        _output("x" * 300),
    ),
    Case(
        "c6-output-name-250",
        "-o with a 250-character name (valid)",
        Status.OK,
        "",
        _output("y" * 250),
    ),
    Case(
        "c6-output-parent-file",
        "-o inside a regular file",
        Status.ERROR,
        "output folder",
        _output("parent-is-a-file"),
    ),
    Case(
        "c7-one-message-ekf",
        "one message per topic: EKF",
        Status.ERROR,
        "at least 10",
        _one_per_topic("ekf-kinematic"),
    ),
    Case(
        "c7-one-message-smoother",
        "one message per topic: smoother",
        Status.ERROR,
        "at least 10",
        _one_per_topic("isam2"),
    ),
    Case(
        "c8-dvl-all-invalid",
        "every DVL report lost-track: EKF",
        Status.OK,
        "flagged",
        _dvl_all_invalid,
    ),
    Case(
        "c8-mcap-storage-missing",
        "mcap bag folder without its .mcap",
        Status.ERROR,
        "storage files that are not there",
        _storage_missing,
    ),
    Case(
        "c8-metadata-zero-counts",
        "metadata.yaml says 0 messages everywhere",
        Status.OK,
        "",
        _zero_counts,
    ),
    Case(
        "c8-sqlite3-empty",
        "sqlite3 bag whose messages table is empty",
        Status.ERROR,
        "has no messages",
        _sqlite3_rows_deleted,
    ),
)
