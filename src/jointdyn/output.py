"""Writing results to the paths a user names: never half a file, never destroy what is there.

- A regular file (or a symbolic link to one, or a new path) is written
  through a temporary file in the same folder and an atomic rename: a
  crash leaves the old file or the new one, never half of either; a link
  stays a link and its target is replaced.
- Anything else that exists at the path (a character device such as
  ``/dev/stdout`` or ``/dev/null``, a pipe, a socket) is written through:
  opened and written, never replaced by a regular file.
- Every write is checked: a full disk (``ENOSPC``, also from a device such
  as ``/dev/full``) is an error, nothing is claimed.
- :func:`write_all` commits several outputs of one command together: all
  regular targets are written to temporary files and flushed first, then
  the pass-through targets, then the renames, so that a failure leaves none
  of them (no figure without its JSON).
- :func:`check` refuses a path that cannot be written (a directory, a
  folder that is a file) before any computation, with a message naming the
  option.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from pathlib import Path


class OutputError(OSError):
    """An output path that cannot be written; the message names the path and why."""


def json_bytes(payload: dict) -> bytes:
    """`payload` as indented JSON (UTF-8); NaN and inf refused with a ValueError."""
    return json.dumps(payload, indent=2, allow_nan=False).encode("utf-8")


def _status(path: Path):
    """``os.stat`` of `path` following links, or None if nothing is there (or a dangling link)."""
    try:
        return os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None


def check(path, option: str = "output") -> Path:
    """`path` as a Path if it can be written, else :class:`OutputError` naming `option`.

    Refused: an existing directory; a path whose folder (or an ancestor
    folder) exists but is not a directory. A folder that does not exist yet
    is created when writing.
    """
    path = Path(path)
    status = _status(path)
    if status is not None and stat.S_ISDIR(status.st_mode):
        raise OutputError(f"`{option}` {path}: is a directory; give a file name")
    if status is None or stat.S_ISREG(status.st_mode):
        folder = Path(os.path.realpath(path)).parent
        for ancestor in (folder, *folder.parents):
            found = _status(ancestor)
            if found is None:
                continue
            if not stat.S_ISDIR(found.st_mode):
                raise OutputError(f"`{option}` {path}: {ancestor} is not a directory")
            break
    return path


def _passes_through(path: Path) -> bool:
    status = _status(path)
    return status is not None and not stat.S_ISREG(status.st_mode) and not stat.S_ISDIR(status.st_mode)


def _write_through(path: Path, data: bytes) -> None:
    try:
        with open(path, "wb", buffering=0) as stream:
            view = memoryview(data)
            while view:
                written = stream.write(view)
                view = view[written:]
    except OSError as error:
        raise OutputError(f"{path}: {error.strerror or error}") from None


def _temporary(path: Path, data: bytes) -> tuple[Path, str]:
    """Write `data` to a flushed temporary file beside the (resolved) target; returns ``(target, temporary)``."""
    target = Path(os.path.realpath(path))
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{path}: its folder {target.parent} is not a directory") from None
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
    except OSError as error:
        os.unlink(temporary)
        raise OutputError(f"{path}: {error.strerror or error}") from None
    except BaseException:
        os.unlink(temporary)
        raise
    return target, temporary


def write(path, data: bytes) -> None:
    """Write `data` to `path` (see the module docstring)."""
    write_all({path: data})


def write_all(outputs: dict) -> None:
    """Write every ``{path: bytes}`` of `outputs`, committed together (see the module docstring).

    Raises
    ------
    OutputError
        Naming the path that failed; then no regular target was changed.
    """
    items = [(check(path), data) for path, data in outputs.items()]
    staged = []
    try:
        for path, data in items:
            if not _passes_through(path):
                staged.append(_temporary(path, data))
        for path, data in items:
            if _passes_through(path):
                _write_through(path, data)
    except BaseException:
        for _, temporary in staged:
            if os.path.exists(temporary):
                os.unlink(temporary)
        raise
    for target, temporary in staged:
        os.replace(temporary, target)
