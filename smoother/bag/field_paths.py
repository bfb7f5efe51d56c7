"""Field paths into any message type the bag defines: check one, list the numeric ones.

A path is dotted field names with ``[i]`` for an element of an array or sequence:
``thruster``, ``fin[0]``, ``pose.pose.position.z``, ``beams[2].distance``. It must end
at a numeric leaf (an integer, a float or a bool), which :func:`check_field_path`
verifies against the type definitions of the bag's own type store (ROS 1 and ROS 2
mcap bags carry them; ``--msg-dir`` adds the others). A path that does not exist is
an error naming the numeric fields the type has (:func:`numeric_field_paths`).
"""

from __future__ import annotations

import re
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys.store import Typestore

NUMERIC_TYPES = frozenset(
    {
        "bool",
        "byte",
        "char",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "float32",
        "float64",
    }
)
_SEGMENT_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")
#: Numeric paths listed in an error message at most.
MAX_LISTED = 40


def _fields(typestore: Typestore, msgtype: str) -> list[tuple[str, tuple[int, Any]]]:
    return [(name, (int(kind), spec)) for name, (kind, spec) in typestore.fielddefs[msgtype][1]]


def check_field_path(typestore: Typestore, msgtype: str, path: str) -> str | None:
    """``None`` when ``path`` ends at a numeric field of ``msgtype``, else the problem."""
    current = msgtype
    segments = path.split(".")
    for position, segment in enumerate(segments):
        match = _SEGMENT_RE.match(segment)
        if match is None:
            return f"{segment!r} is not a field name"
        name, index = match.group(1), match.group(2)
        fields = dict(_fields(typestore, current))
        if name not in fields:
            return f"{current} has no field {name!r}"
        kind, spec = fields[name]
        if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (kind, spec), length = spec
            if index is None:
                return f"{name} is an array: give an element, e.g. {name}[0]"
            if length and int(index) >= int(length):
                return f"{name} has {length} elements: {name}[{index}] does not exist"
        elif index is not None:
            return f"{name} is not an array: drop [{index}]"
        last = position == len(segments) - 1
        if kind == Nodetype.BASE:
            if not last:
                return f"{name} is a {spec[0]}, it has no fields"
            if spec[0] not in NUMERIC_TYPES:
                return f"{name} is a {spec[0]}, not a number"
            return None
        if kind != Nodetype.NAME:
            return f"{name} is not readable as a number"
        if last:
            return f"{name} is a {spec}, not a number: name one of its fields"
        current = spec
    return f"{path!r} is empty"


def numeric_field_paths(typestore: Typestore, msgtype: str) -> list[str]:
    """Every numeric leaf of ``msgtype`` as a path (arrays as ``name[i]``), header excluded."""
    out: list[str] = []

    def walk(prefix: str, typename: str, depth: int) -> None:
        if depth > 6:
            return
        for name, (kind, spec) in _fields(typestore, typename):
            if not prefix and name == "header":
                continue
            path = f"{prefix}{name}"
            if kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
                (inner, inner_spec), length = spec
                element = f"{path}[i]" if not length else f"{path}[0..{int(length) - 1}]"
                if inner == Nodetype.BASE and inner_spec[0] in NUMERIC_TYPES:
                    out.append(element)
                elif inner == Nodetype.NAME:
                    walk(f"{element}.", inner_spec, depth + 1)
            elif kind == Nodetype.BASE:
                if spec[0] in NUMERIC_TYPES:
                    out.append(path)
            elif kind == Nodetype.NAME:
                walk(f"{path}.", spec, depth + 1)

    walk("", msgtype, 0)
    return out


def field_path_problem(typestore: Typestore, msgtype: str, paths: list[str]) -> str | None:
    """The first problem of ``paths`` in ``msgtype``, with the numeric fields it has; or None."""
    for path in paths:
        problem = check_field_path(typestore, msgtype, path)
        if problem is not None:
            available = numeric_field_paths(typestore, msgtype)
            listing = ", ".join(available[:MAX_LISTED])
            more = (
                f" (and {len(available) - MAX_LISTED} more)" if len(available) > MAX_LISTED else ""
            )
            return (
                f"field {path!r}: {problem}; the numeric fields of {msgtype} are: "
                f"{listing or 'none'}{more}"
            )
    return None
