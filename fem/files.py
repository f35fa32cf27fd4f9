"""Files written whole or not at all: a run stopped while writing leaves the old file (or none),
never a truncated one that a later run would take for a result."""
from __future__ import annotations

import os
import pickle
import tempfile
from pathlib import Path
from typing import Callable

__all__ = ["write_atomic", "write_pickle", "read_pickle"]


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


def write_pickle(path, obj):
    write_atomic(path, lambda f: pickle.dump(obj, f, protocol=pickle.HIGHEST_PROTOCOL))


def read_pickle(path):
    with open(path, "rb") as f:
        return pickle.load(f)
