"""A path checkpoint on disk without pickle: an ``.npz`` of the tree's arrays and one JSON string
of everything else.

The tree is built of None, bools, numbers, strings, lists, tuples, dicts with string keys, numpy
arrays (numeric or string; each stored as its own member of the archive, referenced from the
JSON by name) and dataclass instances (stored by their fields). Reading rebuilds a dataclass
only from the ``types`` the reader names (the driver's own and its solver's state type): a
checkpoint never imports or runs anything, whoever wrote it. :data:`FORMAT` is written with the
tree; a file of another format, a damaged one or one that does not decode raises
`fem.files.Unreadable`.
"""
from __future__ import annotations

import dataclasses
import json

import numpy as np

from fem.files import READ_ERRORS, Unreadable, read_npz, write_npz

__all__ = ["FORMAT", "save", "load"]

#: version of this layout; bump it when it changes
FORMAT = 1


def _name(cls):
    return f"{cls.__module__}.{cls.__qualname__}"


def _encode(obj, arrays):
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    if isinstance(obj, np.ndarray):
        name = f"a{len(arrays)}"
        arrays[name] = obj
        return {"array": name}
    if isinstance(obj, list):
        return [_encode(v, arrays) for v in obj]
    if isinstance(obj, tuple):
        return {"tuple": [_encode(v, arrays) for v in obj]}
    if isinstance(obj, dict):
        if not all(isinstance(k, str) for k in obj):
            raise TypeError(f"a checkpoint holds dicts with string keys only, got {list(obj)!r}")
        return {"dict": {k: _encode(v, arrays) for k, v in obj.items()}}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"object": _name(type(obj)),
                "fields": {f.name: _encode(getattr(obj, f.name), arrays) for f in dataclasses.fields(obj)}}
    raise TypeError(f"a checkpoint cannot hold a {type(obj).__name__}")


def _decode(x, arrays, types):
    if isinstance(x, list):
        return [_decode(v, arrays, types) for v in x]
    if not isinstance(x, dict):
        return x
    if "array" in x:
        return arrays[x["array"]]
    if "tuple" in x:
        return tuple(_decode(v, arrays, types) for v in x["tuple"])
    if "dict" in x:
        return {k: _decode(v, arrays, types) for k, v in x["dict"].items()}
    if x.get("object") not in types:
        raise Unreadable(f"an object of type {x.get('object')!r}, not one of {sorted(types)}")
    return types[x["object"]](**{k: _decode(v, arrays, types) for k, v in x["fields"].items()})


def save(path, tree):
    """``tree`` to ``path`` atomically (`fem.files.write_npz`)."""
    arrays = {}
    text = json.dumps({"format": FORMAT, "tree": _encode(tree, arrays)})
    write_npz(path, tree=text, **arrays)


def load(path, types):
    """The tree saved at ``path``; ``types``: the dataclasses it may hold. Raises
    `fem.files.Unreadable`."""
    arrays = read_npz(path, ("tree",))
    try:
        doc = json.loads(str(arrays.pop("tree")))
        if doc.get("format") != FORMAT:
            raise Unreadable(f"format {doc.get('format')!r}, not {FORMAT}")
        return _decode(doc["tree"], arrays, {_name(t): t for t in types})
    except (*READ_ERRORS, TypeError, AttributeError) as exc:
        raise Unreadable(f"{type(exc).__name__}: {exc}") from None
