"""TOML text with comments: a document written by ``tomli_w`` with comment lines added.

``comments`` maps ``(table, key)`` to the lines to put above that key's assignment in that
table (``("vehicle", "added_mass")``; an array of tables is named as in its header,
``("vehicle.thrusters", "time_constant")``, and the comment goes above the key in every
entry); ``header`` lines go on top. Each line becomes ``# line``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import tomli_w

_TABLE = re.compile(r"^\[\[?([^\]]+)\]\]?\s*$")
_KEY = re.compile(r"^([A-Za-z0-9_-]+)\s*=")


def commented_toml(
    document: Mapping[str, Any],
    *,
    header: Sequence[str] = (),
    comments: Mapping[tuple[str, str], Sequence[str]] | None = None,
) -> str:
    """``tomli_w.dumps(document)`` with ``header`` on top and ``comments`` above their keys."""
    wanted = comments or {}
    out = [f"# {line}".rstrip() for line in header]
    table = ""
    for line in tomli_w.dumps(dict(document)).splitlines():
        if match := _TABLE.match(line):
            table = match.group(1).strip()
        elif (match := _KEY.match(line)) and (table, match.group(1)) in wanted:
            out.extend(f"# {text}".rstrip() for text in wanted[(table, match.group(1))])
        out.append(line)
    return "\n".join(out) + "\n"
