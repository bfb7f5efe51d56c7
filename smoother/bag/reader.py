"""Open ROS 1 bags, ROS 2 bag folders (sqlite3 or mcap) or split bags as one mission.

All formats go through :class:`rosbags.highlevel.AnyReader`, which merges the
files of a split recording into one stream in log-time order. Everything rosbags
can raise while opening or reading is turned into a one-line
:class:`~smoother.errors.BagError` that names the file and the likely fix.

Message definitions: ROS 1 bags carry theirs; ROS 2 bags may carry none
(recorded before Iron) or lack those of custom driver messages. Standard types
then come from rosbags' Humble type store, custom ones from a ``.msg`` folder
laid out as ``DIR/<package>/msg/<Name>.msg``, registered on the reader's type
store after opening.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import apsw
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import Connection, Nodetype
from rosbags.interfaces.typing import Typesdict
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import ReaderError as Ros2ReaderError
from rosbags.rosbag2 import storage_mcap
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from smoother.bag.framing import check_framing
from smoother.errors import BagError

#: Errors rosbags raises for unreadable or damaged input.
ROSBAGS_ERRORS: tuple[type[Exception], ...] = (
    AnyReaderError,
    Ros1ReaderError,
    Ros2ReaderError,
    SerdeError,
    TypesysError,
)
#: Errors the libraries under rosbags raise on damaged bytes: sqlite3 (apsw), zstd, and
#: rosbags' own parsers where a damaged field breaks an assumption (an assert, a length
#: that does not fit an index, a string that is not UTF-8, a record cut short).
DAMAGE_ERRORS: tuple[type[Exception], ...] = (
    *ROSBAGS_ERRORS,
    apsw.Error,
    getattr(storage_mcap, "zstd").ZstdError,  # noqa: B009 (zstd is not re-exported)
    AssertionError,
    OverflowError,
    MemoryError,
    struct.error,
    IndexError,
    TypeError,  # ord() of the empty read at the end of a cut file
    UnicodeDecodeError,
)
#: Characters of a library's error text quoted in a message.
_MAX_DETAIL = 160
#: Errors opening a bag can raise (the above, file system, malformed metadata).
_OPEN_ERRORS: tuple[type[Exception], ...] = (*DAMAGE_ERRORS, OSError, KeyError, ValueError)


@dataclass(frozen=True)
class TopicInfo:
    """One topic of the open bags: its type and message count (over all files)."""

    topic: str
    msgtype: str
    count: int


class BagSet:
    """An open mission: one or more bag files read as one time-ordered stream."""

    def __init__(self, paths: tuple[Path, ...], reader: AnyReader) -> None:
        self.paths = paths
        self.reader = reader
        self.is_ros2 = reader.is2

    @property
    def label(self) -> str:
        """The bag path(s), for messages."""
        if len(self.paths) == 1:
            return str(self.paths[0])
        return f"{self.paths[0]} (+{len(self.paths) - 1} more)"

    @property
    def storage(self) -> str:
        """``ros1``, ``ros2-sqlite3`` or ``ros2-mcap`` (``ros2-mixed`` for mixed folders)."""
        if not self.is_ros2:
            return "ros1"
        ids = {_storage_of(r) for r in self.reader.readers}
        return f"ros2-{ids.pop()}" if len(ids) == 1 else "ros2-mixed"

    @property
    def start_ns(self) -> int:
        """Log time of the first message (0 for an empty bag)."""
        return int(self.reader.start_time) if self.reader.message_count else 0

    @property
    def end_ns(self) -> int:
        """Log time of the last message (0 for an empty bag)."""
        return int(self.reader.end_time) if self.reader.message_count else 0

    @property
    def message_count(self) -> int:
        """Messages in all files."""
        return int(self.reader.message_count)

    def topics(self) -> dict[str, TopicInfo]:
        """Every topic with its type and message count, sorted by name."""
        infos: dict[str, TopicInfo] = {}
        for conn in self.reader.connections:
            old = infos.get(conn.topic)
            count = conn.msgcount + (old.count if old else 0)
            msgtype = conn.msgtype if old is None or old.msgtype == conn.msgtype else "(mixed)"
            infos[conn.topic] = TopicInfo(conn.topic, msgtype, count)
        return dict(sorted(infos.items()))

    def connections(self, topic: str) -> list[Connection]:
        """The connections (over all files) that carry ``topic``."""
        return [c for c in self.reader.connections if c.topic == topic]

    @property
    def typestore(self) -> Typestore:
        """The type store messages are deserialised with."""
        return self.reader.typestore

    def missing_definitions(self, msgtype: str) -> list[str]:
        """Types needed to deserialise ``msgtype`` that the type store lacks (itself first)."""
        missing: list[str] = []
        seen: set[str] = set()

        def visit(name: str) -> None:
            if name in seen:
                return
            seen.add(name)
            definition = self.typestore.fielddefs.get(name)
            if definition is None:
                missing.append(name)
                return
            for _, (kind, spec) in definition[1]:
                visit_node(kind, spec)

        def visit_node(kind: int, spec: Any) -> None:
            if kind == Nodetype.NAME:
                visit(str(spec))
            elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                (sub_kind, sub_spec), _ = spec
                visit_node(sub_kind, sub_spec)

        visit(msgtype)
        return missing

    def deserialize(self, raw: bytes, msgtype: str) -> object:
        """Deserialise one message of ``msgtype`` (ROS 1 or CDR as the bag is)."""
        return self.reader.deserialize(raw, msgtype)


def _storage_of(reader: object) -> str:
    storage = getattr(reader, "storage", None)
    storages = getattr(storage, "storages", [storage])
    names = {type(s).__name__.lower() for s in storages}
    return "mcap" if any("mcap" in n for n in names) else "sqlite3"


@contextmanager
def open_bags(paths: Sequence[Path], *, msg_dir: Path | None = None) -> Iterator[BagSet]:
    """Open ``paths`` as one mission; raise :class:`BagError` for anything unreadable."""
    bag_paths = tuple(_checked_path(Path(p)) for p in paths)
    if not bag_paths:
        raise BagError("no bag given: pass a .bag file, a ROS 2 bag folder, or several of them")
    kinds = {p.suffix == ".bag" for p in bag_paths}
    if len(kinds) > 1:
        raise BagError(
            f"{', '.join(map(str, bag_paths))}: cannot mix ROS 1 .bag files and ROS 2 bags "
            "in one mission"
        )
    extra_types = load_msg_dir(msg_dir) if msg_dir is not None else {}
    reader = _open_reader(bag_paths)
    try:
        bags = BagSet(bag_paths, reader)
        if extra_types:
            _register_types(bags, extra_types, msg_dir)
        yield bags
    finally:
        reader.close()


def _checked_path(path: Path) -> Path:
    if not path.exists():
        raise BagError(f"{path}: no such file or folder")
    if path.is_file() and path.stat().st_size == 0:
        raise BagError(
            f"{path}: the file is empty (0 bytes): the recording never wrote data; "
            "use another copy of the bag"
        )
    if path.is_dir() and not (path / "metadata.yaml").exists():
        raise BagError(
            f"{path}: not a ROS 2 bag folder (no metadata.yaml): give the bag folder, "
            "or the .db3/.mcap file itself"
        )
    return path


def _open_reader(paths: tuple[Path, ...]) -> AnyReader:
    default_store = get_typestore(Stores.ROS2_HUMBLE)
    for path in paths:
        check_framing(path)
    try:
        reader = AnyReader(list(paths), default_typestore=default_store)
        reader.open()
    except _OPEN_ERRORS as err:
        culprit = _find_unreadable(paths) if len(paths) > 1 else paths[0]
        raise BagError(f"{culprit}: {_explain(err)}") from err
    return reader


def _find_unreadable(paths: tuple[Path, ...]) -> Path:
    """The first of several paths that cannot be opened on its own."""
    for path in paths:
        try:
            with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)):
                pass
        except _OPEN_ERRORS:
            return path
    return paths[0]


def _explain(err: Exception) -> str:
    """A one-line explanation of a rosbags error, with the fix when one is known."""
    text = " ".join(str(a) for a in err.args) or type(err).__name__
    text = " ".join(text.split())
    lowered = text.lower()
    if "database files are missing" in lowered:
        return (
            f"the bag folder lists storage files that are not there ({text}): copy the whole "
            "bag folder, or fix relative_file_paths in metadata.yaml"
        )
    if "magic" in lowered and "end" in lowered:
        return (
            f"the mcap file is truncated ({text}): the recording was interrupted; "
            "recover it with `mcap recover`"
        )
    if "magic" in lowered or "not a rosbag" in lowered:
        return f"not a ROS bag ({text}): give a .bag file or a ROS 2 bag folder"
    if "index" in lowered or "header could not be read" in lowered:
        return (
            f"the bag is truncated or its index is damaged ({text}): "
            "re-index it with `rosbag reindex` and retry"
        )
    if isinstance(err, apsw.Error) or "malformed" in lowered or "database" in lowered:
        return f"the sqlite3 database is damaged ({text}): use another copy of the bag"
    if isinstance(err, KeyError) and err.args == ("unknown",):
        return (
            "the bag marks some message definitions 'unknown' (recorded without the driver's "
            "message package), which rosbags cannot open in sqlite3 bags: re-record with the "
            "package installed, or convert the bag with `ros2 bag convert` where it is"
        )
    if "unrecognized storage format" in lowered:
        return (
            f"not a bag ({text}): ROS 1 bags end in .bag; ROS 2 bags are folders with "
            "metadata.yaml, or .db3/.mcap files"
        )
    if isinstance(err, KeyError):
        return (
            f"unsupported bag metadata (key {text}): the bag was written by a recorder "
            "this rosbags version cannot read"
        )
    if isinstance(err, DAMAGE_ERRORS):
        return describe_damage(err)
    return f"cannot read the bag: {text}"


def describe_damage(err: BaseException) -> str:
    """What a damage error (:data:`DAMAGE_ERRORS`) says about the bytes, and the fix."""
    text = " ".join(" ".join(str(a) for a in err.args).split())
    if len(text) > _MAX_DETAIL:
        text = text[: _MAX_DETAIL - 3] + "..."
    what = {
        "ZstdError": "a zstd-compressed chunk is corrupt",
        "CorruptError": "the sqlite3 database is damaged",
        "MemoryError": "a record claims more memory than the machine has",
        "OverflowError": "a record length or count is out of range",
        "AssertionError": "a record's header does not hold what its type requires",
    }.get(type(err).__name__, "a record is damaged")
    if isinstance(err, apsw.Error):
        what = "the sqlite3 database is damaged"
    detail = f"{type(err).__name__}: {text}" if text else type(err).__name__
    return f"{what} ({detail}): the file is damaged; use another copy of the bag"


def load_msg_dir(msg_dir: Path) -> Typesdict:
    """Parse every ``msg_dir/<package>/msg/<Name>.msg`` into rosbags type definitions."""
    if not msg_dir.is_dir():
        raise BagError(f"--msg-dir {msg_dir}: no such folder (expected DIR/<package>/msg/*.msg)")
    files = sorted(msg_dir.glob("*/msg/*.msg"))
    if not files:
        raise BagError(
            f"--msg-dir {msg_dir}: no .msg files found: lay them out as "
            f"{msg_dir}/<package>/msg/<Name>.msg"
        )
    types: Typesdict = {}
    for path in files:
        name = f"{path.parent.parent.name}/msg/{path.stem}"
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
        except (TypesysError, UnicodeDecodeError, OSError) as err:
            raise BagError(f"{path}: not a valid .msg definition: {err}") from err
    return types


def _register_types(bags: BagSet, types: Typesdict, msg_dir: Path | None) -> None:
    """Register the ``.msg`` types the bag does not define itself (the bag's own win)."""
    store = bags.typestore
    new = {name: d for name, d in types.items() if name not in store.fielddefs}
    if not new:
        return
    standard = get_typestore(Stores.ROS2_HUMBLE if bags.is_ros2 else Stores.ROS1_NOETIC)
    try:
        store.register(new)
        # Dependencies such as std_msgs/Header come from the standard store of the
        # bag's ROS version when the bag does not define them.
        while deps := {
            dep: standard.fielddefs[dep]
            for name in new
            for dep in bags.missing_definitions(name)
            if dep in standard.fielddefs
        }:
            store.register(deps)
    except TypesysError as err:
        raise BagError(f"--msg-dir {msg_dir}: {err}") from err
