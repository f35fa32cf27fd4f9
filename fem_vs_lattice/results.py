"""Run records on disk: JSON written atomically (temporary file, fsync, rename): a reader sees the
old file or the new one, never a part; an interrupted write removes its temporary file."""
from __future__ import annotations

import json
import math
import os
import tempfile


def _check_finite(obj, where="result"):
    """NaN or inf never leaves the project as a number."""
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ValueError(f"non-finite number in {where}")
    if isinstance(obj, dict):
        for k, v in obj.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(obj, (list, tuple)):
        for i, v in enumerate(obj):
            _check_finite(v, f"{where}[{i}]")


def write_json(path, record) -> None:
    _check_finite(record)
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{os.path.basename(path)}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(record, fh, indent=1, allow_nan=False)
            fh.write("\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:  # interrupted or failed: no half-written file stays behind
        os.unlink(tmp)
        raise


def read_json(path):
    with open(path) as fh:
        return json.load(fh)
