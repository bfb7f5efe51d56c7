"""Compare two output trees of hydronav (demo, compare, reconstruct) up to run times.

    .venv/bin/python scripts/compare_outputs.py BEFORE/ AFTER/

Used to show that a change of structure changed no result: both trees must hold the
same files, and every file must be byte-identical except what measures the run rather
than the mission: in JSON the keys of :data:`VOLATILE_KEYS` and those ending in
``_time_s`` (stage times, per-update times, the version, the creation time, the command
line), in CSV the ``run_time_s`` column, in ``report.html`` the run-time column of the
metrics table (and which cell of it is marked best), the creation time and the command
line. ``--ignore KEY`` also leaves out what a change added on purpose (a JSON key, a
CSV or HTML table column, an HTML section of that id). Prints one line per difference;
exit status 1 if there is any.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
import sys
from pathlib import Path
from typing import Any

#: JSON keys whose values are times of the run (or the software version), not results.
VOLATILE_KEYS = frozenset(
    {
        "timing_s",
        "stage_seconds",
        "update_ms",
        "run_time_s",
        "hydronav_version",
        "created_utc",
        "command",
    }
)
_VOLATILE_COLUMNS = frozenset({"run_time_s"})
_RUN_TIME_HEADER = "run time [s]"
_MASKED_ROWS = ("created", "command")


def _without_volatile(value: Any, ignored: frozenset[str]) -> Any:
    if isinstance(value, dict):
        return {
            k: _without_volatile(v, ignored)
            for k, v in value.items()
            if k not in VOLATILE_KEYS and k not in ignored and not k.endswith("_time_s")
        }
    if isinstance(value, list):
        return [_without_volatile(v, ignored) for v in value]
    return value


def _csv_rows(text: str, ignored: frozenset[str]) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        return rows
    dropped = _VOLATILE_COLUMNS | ignored
    keep = [i for i, name in enumerate(rows[0]) if name not in dropped]
    return [[row[i] for i in keep if i < len(row)] for row in rows]


def _html_masked(text: str, ignored: frozenset[str]) -> str:
    """The report with its run-time column, creation time and command line masked, and the
    sections and table columns named in ``ignored`` left out."""
    for name in ignored:
        text = re.sub(rf'<section id="{re.escape(name)}">.*?</section>', "", text, flags=re.S)
    cells = re.split(r"(<t[hd][^>]*>.*?</t[hd]>)", text, flags=re.S)
    out: list[str] = []
    position = -1  # cell index within the current table row
    run_time_column = None
    dropped: set[int] = set()
    for piece in cells:
        if not piece.startswith("<t"):
            if "<table" in piece:
                run_time_column, dropped = None, set()
            if "<tr" in piece:
                position = -1
            out.append(piece)
            continue
        position += 1
        name = re.sub(r"<[^>]+>", "", piece)
        if piece.startswith("<th") and name == _RUN_TIME_HEADER:
            run_time_column = position
        if piece.startswith("<th") and name in ignored:
            dropped.add(position)
        if position in dropped:
            continue
        masked = piece.startswith("<td") and position == run_time_column
        out.append("<td>*</td>" if masked else piece)
    joined = "".join(out)
    for row in _MASKED_ROWS:
        joined = re.sub(rf"(<th>{row}</th>\s*<td>).*?(</td>)", r"\1*\2", joined, flags=re.S)
    return joined


def differs(before: Path, after: Path, ignored: frozenset[str] = frozenset()) -> bool:
    """Whether two files differ in anything but run times and the ``ignored`` keys (JSON),
    columns (CSV, HTML tables) and sections (HTML) (module docstring)."""
    a, b = before.read_bytes(), after.read_bytes()
    if a == b:
        return False
    suffix = before.suffix
    if suffix == ".json":
        return bool(
            _without_volatile(json.loads(a), ignored) != _without_volatile(json.loads(b), ignored)
        )
    if suffix == ".csv":
        return _csv_rows(a.decode(), ignored) != _csv_rows(b.decode(), ignored)
    if suffix == ".html":
        return _html_masked(a.decode(), ignored) != _html_masked(b.decode(), ignored)
    return True


def compare_trees(before: Path, after: Path, ignored: frozenset[str] = frozenset()) -> list[str]:
    """One line per file present in only one tree or differing in more than run times."""
    files_a = {p.relative_to(before) for p in before.rglob("*") if p.is_file()}
    files_b = {p.relative_to(after) for p in after.rglob("*") if p.is_file()}
    problems = [f"only in {before}: {p}" for p in sorted(files_a - files_b)]
    problems += [f"only in {after}: {p}" for p in sorted(files_b - files_a)]
    problems += [
        f"differs: {p}"
        for p in sorted(files_a & files_b)
        if differs(before / p, after / p, ignored)
    ]
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument(
        "--ignore",
        action="append",
        default=[],
        metavar="KEY",
        help="also leave out this JSON key, CSV or HTML table column and HTML section "
        "(an output a change added on purpose); repeatable",
    )
    args = parser.parse_args(argv)
    problems = compare_trees(args.before, args.after, frozenset(args.ignore))
    for line in problems:
        print(line)
    count = len({p.relative_to(args.before) for p in args.before.rglob("*") if p.is_file()})
    print(f"{count} files compared, {len(problems)} differ beyond run times")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
