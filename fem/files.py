"""Stored files of the project, written whole or not at all and read without unpickling.

Writes go to a temporary file beside the target, fsync, then rename: a run stopped while writing
leaves the old file (or none), never a truncated one that a later run would take for a result.
Arrays are stored as ``.npz`` of plain (non-object) arrays and read with ``allow_pickle=False``:
loading a cache file never runs code, whoever wrote it. A file that cannot be taken for what its
name says (cut short, garbage, other keys or shapes, another version) raises :class:`Unreadable`;
its reader names it on stderr (:func:`say_unreadable`) and recomputes it.
"""
from __future__ import annotations

import os
import sys
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = ["write_atomic", "write_npz", "read_npz", "Unreadable", "READ_ERRORS", "say_unreadable"]

#: what reading a damaged or foreign file raises (a truncated zip, pickled or object data, ...)
READ_ERRORS = (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error)


class Unreadable(Exception):
    """A stored file that is not what its name says; the message says why."""


def write_atomic(path, write: Callable):
    """``write(binary file)`` into a temporary file beside ``path``, then renamed onto it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())    # on disk before the rename: a crash leaves old or new
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def write_npz(path, **arrays):
    """The arrays (strings and numbers included) as an ``.npz``, atomically; object arrays are
    refused (they would be pickled)."""
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrays.items():
        if v.dtype.hasobject:
            raise TypeError(f"array {k!r} holds Python objects: not stored (it would be pickled)")
    write_atomic(path, lambda f: np.savez(f, **arrays))


def read_npz(path, keys=()) -> dict:
    """Every array of the ``.npz`` at ``path``, read now (a damaged member fails here, not later),
    with ``allow_pickle=False``; a file that is no zip archive is not handed to numpy at all
    (which would take it for a pickle). Raises :class:`Unreadable` (the reason: the error, or the
    missing ``keys``) for anything but an archive holding at least ``keys``."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(2)
        if head != b"PK":
            raise Unreadable("not an .npz archive" + ("" if head else ": empty file"))
        with np.load(path, allow_pickle=False) as data:
            missing = sorted(set(keys) - set(data.files))
            if missing:
                raise Unreadable(f"no {', '.join(missing)}")
            return {k: data[k] for k in data.files}
    except READ_ERRORS as exc:
        raise Unreadable(f"{type(exc).__name__}: {exc}") from None


def say_unreadable(path, reason, then="recomputing", what="cache entry"):
    """The one stderr line for an unreadable stored file: which file, why, and what follows."""
    print(f"{what} {path} unreadable ({reason}): {then}", file=sys.stderr, flush=True)
