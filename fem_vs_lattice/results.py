"""Files the project writes into the repository (run records, report pages, figures), each written
atomically (`fem.files.write_atomic`: temporary file, fsync, rename): a reader sees the old file
or the new one, never a part; an interrupted write removes its temporary file."""
from __future__ import annotations

import json
import math
import os

from fem.files import write_atomic

#: the repository's root, its reports folder (the report's pages and figures) and the committed
#: data the report reads
REPOSITORY = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
REPORTS = os.path.join(REPOSITORY, "reports")
DATA = os.path.join(REPORTS, "data")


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
    write_text(path, json.dumps(record, indent=1, allow_nan=False) + "\n")


def write_text(path, text) -> None:
    """``text`` (a report page, a table) to ``path``, UTF-8, atomically."""
    write_atomic(path, lambda fh: fh.write(text.encode()))


def write_figure(fig, path, dpi=120) -> None:
    """The matplotlib figure as a PNG at ``path``, atomically."""
    write_atomic(path, lambda fh: fig.savefig(fh, format="png", dpi=dpi))


def read_json(path):
    with open(path) as fh:
        return json.load(fh)
