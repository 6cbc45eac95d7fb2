"""Crash-safe writes of run files, and the error for a run file that cannot be read.

A file written here holds either its old content or its complete new content,
whatever stops the process (an exception, SIGINT, SIGKILL, a power cut): the
data goes to a temporary file in the same directory, is flushed to disk
(`fsync`), and replaces the target in one rename (`os.replace`), after which
the directory itself is synced so that the rename is durable too.

Temporary files are hidden (`.NAME.PID.XXXXXXXX.tmp[.SUFFIX]`) and removed on
failure; one left behind by a killed process is removed by
:func:`remove_stale_temps`.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = [
    "RunFileError",
    "atomic_dir",
    "atomic_path",
    "file_digest",
    "fsync_dir",
    "fsync_file",
    "read_json",
    "remove_stale_temps",
    "write_bytes",
    "write_json",
    "write_text",
]

_TEMP = re.compile(r"^\..+\.\d+\.[0-9a-f]{8}\.tmp(\.[A-Za-z0-9]+)?$")


class RunFileError(Exception):
    """A file of a run or sweep directory is missing, truncated or corrupt.

    ``str(error)`` is one line naming the file; :attr:`path` is the file and
    :attr:`help` says what to do about it. Raised before anything is written,
    so the files that were good stay as they were.
    """

    def __init__(self, path: str | os.PathLike[str], problem: str, help: str | None = None) -> None:
        self.path = Path(path)
        self.problem = problem
        self.help = help
        super().__init__(f"`{self.path}` {problem}")


def _temp_name(path: Path) -> Path:
    # The real suffix is kept last: writers such as SB3's append `.zip`/`.pkl` to a path without one.
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp{path.suffix}")


def fsync_file(path: str | os.PathLike[str]) -> None:
    """Flushes a file that another library wrote (and closed) to disk."""
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def fsync_dir(path: str | os.PathLike[str]) -> None:
    """Makes the entries of a directory (a rename into it) durable; a no-op where directories cannot be opened."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # pragma: no cover - Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - filesystems without directory fsync
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside `path` to write to (for writers that take a file name).

    When the block ends normally, the file written there is synced and replaces
    `path`; when it raises (or is interrupted), the temporary file is removed
    and `path` is untouched.
    """
    target = Path(path)
    tmp = _temp_name(target)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to `{tmp}` for `{target}`")
        fsync_file(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fsync_dir(target.parent)


@contextmanager
def atomic_dir(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary directory beside `path` to fill; when the block ends normally, it becomes `path`.

    Every file in it is synced before the rename. `path` must not exist yet
    (remove a stale one first); on failure the temporary directory is removed.
    """
    target = Path(path)
    tmp = _temp_name(target)
    tmp.mkdir(parents=True)
    try:
        yield tmp
        for f in tmp.rglob("*"):
            if f.is_file():
                fsync_file(f)
        fsync_dir(tmp)
        os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    fsync_dir(target.parent)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Writes `data` to `path` atomically."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Writes `text` (UTF-8) to `path` atomically."""
    write_bytes(path, text.encode())


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Writes `data` as indented JSON to `path` atomically."""
    write_text(path, json.dumps(data, indent=2) + "\n")


def read_json(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """The JSON object in `path`; a missing, unreadable or non-object file is a :class:`RunFileError`.

    `what` names the file's role in the error's help (e.g. "the run record").
    """
    target = Path(path)
    try:
        text = target.read_bytes().decode()
    except FileNotFoundError:
        raise RunFileError(target, "is missing", f"{what} should be here; restore it from a backup") from None
    except UnicodeDecodeError:
        raise RunFileError(
            target, "is not UTF-8 text: it is corrupt", f"{what} is damaged; restore it from a backup"
        ) from None
    except OSError as e:
        raise RunFileError(target, f"cannot be read ({type(e).__name__}: {e})", f"{what} is unreadable") from None
    try:
        data = json.loads(text)
    except ValueError as e:
        problem = "is empty" if not text.strip() else f"is not valid JSON ({e})"
        raise RunFileError(
            target, f"{problem}: it is truncated or corrupt", f"{what} is damaged; restore it from a backup"
        ) from None
    if not isinstance(data, dict):
        raise RunFileError(
            target, f"holds a JSON {type(data).__name__}, not an object: it is corrupt", f"{what} is damaged"
        )
    return data


def file_digest(path: str | os.PathLike[str]) -> str:
    """The SHA-256 of a file's bytes, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def remove_stale_temps(directory: str | os.PathLike[str]) -> list[Path]:
    """Removes the temporary files and directories that killed writers left in `directory`; returns them.

    Only call it when no other process writes to `directory` (a run holds its lock).
    """
    removed: list[Path] = []
    root = Path(directory)
    if not root.is_dir():
        return removed
    for p in root.iterdir():
        if _TEMP.match(p.name):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                p.unlink(missing_ok=True)
            removed.append(p)
    return removed
