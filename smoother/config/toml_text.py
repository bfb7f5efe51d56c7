"""Readable TOML text for the configurations hydronav writes.

:func:`dumps` lays a document out the way the packaged configurations are
written by hand: tables down to ``[section.sensor]`` (depth 2), smaller
tables inline (``mounting = { rpy_deg = [0.0, 0.0, 45.0], t_b = [...] }``),
arrays of numbers on one line, a matrix one row per line, arrays of tables as
``[[vehicle.thrusters]]``. Given the text of the configuration it was copied
from (``template``), it edits that text instead: every value that is the same
keeps its place, layout and comments; changed values are written anew
(without the old value's trailing comment, which described the old value),
new keys added, keys no longer there removed. tomlkit does the parsing and
the writing.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import tomlkit
from tomlkit.container import Container
from tomlkit.items import AoT, Array, InlineTable, Item, Table

#: Tables nested this deep (``sensors.imu.mounting`` is 3) are written inline.
INLINE_DEPTH = 3
#: An array of numbers longer than this on one line is split, one value per line.
LINE_WIDTH = 88


def dumps(
    document: Mapping[str, Any],
    *,
    template: str | None = None,
    header: str | None = None,
    notes: Mapping[str, str] | None = None,
    table_notes: Mapping[str, Sequence[str]] | None = None,
) -> str:
    """TOML text of ``document`` (plain dicts, lists, numbers, strings, booleans).

    ``template``: TOML text whose layout and comments are kept where its values
    equal ``document``'s. ``header``: comment lines put first (without ``#``).
    ``notes``: a trailing comment per dotted key (``sensors.dvl.rate_hz``);
    ``table_notes``: comment lines under a table's header, per dotted table name.
    """
    doc = tomlkit.parse(template) if template is not None else tomlkit.document()
    _update(doc, document, depth=1)
    for path, note in (notes or {}).items():
        *tables, key = path.split(".")
        container: Any = doc
        for name in tables:
            container = container[name]
        container[key].comment(note)
        container[key].trivia.comment_ws = "   "
    text = _spaced(tomlkit.dumps(doc))
    for table, lines in (table_notes or {}).items():
        text = text.replace(
            f"\n[{table}]\n", f"\n[{table}]\n" + "".join(f"# {line}\n" for line in lines), 1
        )
    if header:
        text = "".join(f"# {line}\n" for line in header.splitlines()) + text
    return text


def _update(container: Container | Table, new: Mapping[str, Any], depth: int) -> None:
    """Make ``container`` hold ``new``, keeping every item whose value is unchanged."""
    for key in [k for k in container if k not in new]:
        del container[key]
    for key, value in new.items():
        if key in container:
            old = container[key]
            if _plain(old) == value:
                continue
            if isinstance(value, Mapping) and isinstance(old, Table):
                _update(old, value, depth + 1)
                continue
            container[key] = item(value, depth)
            _drop_comment(container[key])
        else:
            container[key] = item(value, depth)


def _drop_comment(value: Any) -> None:
    """Remove the trailing comment a replaced value inherited from the one it replaced."""
    if isinstance(value, Item) and not isinstance(value, Table | AoT):
        value.trivia.comment = ""
        value.trivia.comment_ws = ""


def _spaced(text: str) -> str:
    """One blank line before each table header (unless comment lines lead into it), no runs
    of blank lines, one newline at the end. Text with a multi-line string is left as it is."""
    if '"""' in text or "'''" in text:
        return text.rstrip("\n") + "\n"
    lines: list[str] = []
    for line in text.split("\n"):
        blank = not line.strip()
        if blank and (not lines or not lines[-1].strip()):
            continue
        if line.startswith("[") and lines and lines[-1].strip() and not lines[-1].startswith("#"):
            lines.append("")
        lines.append(line)
    while lines and not lines[-1].strip():
        lines.pop()
    return "\n".join(lines) + "\n"


def _plain(value: Any) -> Any:
    return value.unwrap() if isinstance(value, Item) else value


def item(value: Any, depth: int) -> Any:
    """The tomlkit item of ``value`` at nesting ``depth`` (1 = a top-level key)."""
    if isinstance(value, Mapping):
        return _table(value, depth)
    if isinstance(value, list | tuple):
        if value and all(isinstance(v, Mapping) for v in value) and depth < INLINE_DEPTH:
            tables = AoT([])
            for entry in value:
                tables.append(_table(entry, depth, super_table=False))
            return tables
        return _array(list(value), one_line=depth >= INLINE_DEPTH)
    return value


def _table(value: Mapping[str, Any], depth: int, *, super_table: bool | None = None) -> Any:
    if depth >= INLINE_DEPTH:
        return _inline(value, depth)
    nested_only = bool(value) and all(
        isinstance(v, Mapping) or (isinstance(v, list) and v and isinstance(v[0], Mapping))
        for v in value.values()
    )
    is_super = nested_only if super_table is None else super_table
    table = tomlkit.table(is_super_table=is_super)
    for key, entry in value.items():
        table[key] = item(entry, depth + 1)
    return table


def _inline(value: Mapping[str, Any], depth: int) -> InlineTable:
    """``{ key = value, ... }``, spaced as the packaged configurations write it."""
    entries = ", ".join(
        f"{tomlkit.key(key).as_string()} = {_text(item(entry, depth + 1))}"
        for key, entry in value.items()
    )
    parsed = tomlkit.parse(f"v = {{ {entries} }}" if entries else "v = {}")["v"]
    assert isinstance(parsed, InlineTable)
    return parsed


def _text(value: Any) -> str:
    return (value if isinstance(value, Item) else tomlkit.item(value)).as_string()


def _array(values: list[Any], *, one_line: bool) -> Array:
    """An array: of numbers on one line (split if longer than :data:`LINE_WIDTH`), of rows
    one row per line; everything on one line inside an inline table (``one_line``)."""
    array = tomlkit.array()
    for entry in values:
        array.append(
            _array(list(entry), one_line=True) if isinstance(entry, list | tuple) else entry
        )
    rows = any(isinstance(v, list | tuple | Mapping) for v in values)
    if not one_line and (rows or len(array.as_string()) > LINE_WIDTH):
        array.multiline(True)
    return array
