"""Atomic outputs: a failed run leaves nothing that looks like a finished result.

Results are written into a hidden sibling folder (``.NAME.partial-XXXX``) and
renamed into place only when everything inside was written. Single files go
through a temporary sibling and :func:`os.replace`.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from smoother.errors import OutputError


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_output_dir(path: Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a staging folder that becomes ``path`` when the block succeeds.

    Raises :class:`OutputError` if ``path`` exists and ``overwrite`` is false.
    On any exception the staging folder is removed and ``path`` is untouched.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        if path.exists() and not overwrite:
            raise OutputError(
                f"output folder {path} exists already: choose another -o, or remove it first"
            )
        blocker = next((p for p in (parent, *parent.parents) if p.exists()), None)
        if blocker is not None and not blocker.is_dir():
            raise OutputError(
                f"cannot create output folder {_short(path)}: {_short(blocker)} is a file, "
                "not a folder; choose another -o"
            )
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=_hidden(path, "partial"), dir=parent))
        staging.chmod(0o777 & ~_umask())  # mkdtemp makes it private; the result is not
    except OSError as err:
        raise OutputError(f"cannot create output folder {_short(path)}: {err.strerror}") from err
    try:
        yield staging
        try:
            if path.exists():
                old = Path(tempfile.mkdtemp(prefix=_hidden(path, "old"), dir=parent))
                os.replace(path, old / path.name)
                os.replace(staging, path)
                shutil.rmtree(old, ignore_errors=True)
            else:
                os.replace(staging, path)
        except OSError as err:
            raise OutputError(
                f"cannot move the results into {_short(path)}: {err.strerror}"
            ) from err
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


#: Characters of the output name kept in the hidden staging folder's name (its suffixes
#: and mkdtemp's random part must fit the 255-byte name limit too).
_STAGING_NAME = 100


def _hidden(path: Path, kind: str) -> str:
    """The prefix of a hidden sibling of ``path``: ``.NAME.KIND-`` (NAME cut if long)."""
    return f".{path.name[:_STAGING_NAME]}.{kind}-"


def _short(path: Path) -> str:
    """``path`` for a message, its name cut when it is too long to be one."""
    text = str(path)
    return text if len(text) <= 2 * _STAGING_NAME else f"{text[:_STAGING_NAME]}..."


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary sibling and an atomic rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or Path("."))
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; the result is not
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
