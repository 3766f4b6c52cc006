"""A content-addressed memo on disk for the fit's deterministic pieces, so an interrupted fit
resumes where it stopped.

A joint fit (``calibrate_population.py --fit-only --min-ess auto --cross-check``) is some twenty
independent searches of 5-10 min each: the fit at each floor, the reach's targets, the two
cross-check halves. Each is a pure function of its arguments, so its result can be kept under a
key that names everything it depends on: the function, every argument's content (the people's
parameters and outcomes bit for bit, the family searched, the floor, the seed), and the code and
libraries that compute it (this package's fit modules, NumPy's and SciPy's versions). A killed
fit that runs again reads back what it finished; anything that changes the answer changes the
key. Results are stored exactly (floats as ``float.hex``), so a resumed fit gives the same bits
as one run straight through. A file that cannot be read as a result is recomputed, never
trusted.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import fields, is_dataclass

import numpy as np

__all__ = ["Memo", "default_dir"]

# The modules whose code decides the memoised results: a change to any of them is a new key.
_CODE = ("calibrate", "paper.py", "population.py", "memo.py")


def default_dir() -> str:
    """Where the command-line fit keeps its memo: ``$XDG_CACHE_HOME/telescale/fit`` (or
    ``~/.cache/telescale/fit``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "telescale", "fit")


@functools.cache
def _code_digest() -> str:
    import scipy

    h = hashlib.sha256(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    here = os.path.dirname(os.path.abspath(__file__))
    for entry in _CODE:
        path = os.path.join(here, entry)
        names = (
            [f"{entry}/{n}" for n in sorted(os.listdir(path)) if n.endswith(".py")]
            if os.path.isdir(path)
            else [entry]
        )
        for name in names:
            with open(os.path.join(here, name), "rb") as f:
                h.update(name.encode() + b"\0" + f.read())
    return h.hexdigest()


def _feed(h, obj) -> None:
    """Add ``obj``'s content to the hash ``h``, tagged by type so that no two objects of
    different content feed the same bytes."""
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(f"a{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(obj, bool) or obj is None:
        h.update(f"k{obj!r}".encode())
    elif isinstance(obj, float):
        h.update(f"f{obj.hex()}".encode())
    elif isinstance(obj, int | str):
        h.update(f"{type(obj).__name__[0]}{len(str(obj))}:{obj}".encode())
    elif isinstance(obj, tuple | list):
        h.update(f"l{len(obj)}(".encode())
        for x in obj:
            _feed(h, x)
        h.update(b")")
    elif isinstance(obj, dict):
        items = sorted(obj.items(), key=lambda kv: repr(kv[0]))
        h.update(f"d{len(items)}(".encode())
        for k, v in items:
            _feed(h, k)
            _feed(h, v)
        h.update(b")")
    elif hasattr(obj, "to_dict"):  # a Population, a Dist
        h.update(f"o{type(obj).__qualname__}".encode())
        _feed(h, obj.to_dict())
    elif hasattr(obj, "__self__") and hasattr(obj, "__func__"):  # a bound method
        h.update(f"m{obj.__func__.__qualname__}".encode())
        _feed(h, obj.__self__)
    elif is_dataclass(obj):
        h.update(f"c{type(obj).__qualname__}".encode())
        for f in fields(obj):
            if f.compare:  # caches (compare=False) are not content
                _feed(h, f.name)
                _feed(h, getattr(obj, f.name))
    else:
        raise TypeError(f"cannot key a memo on a {type(obj).__name__}")


def key(fn: Callable, args: tuple) -> str:
    """The memo key of ``fn(*args)``: a SHA-256 of the function's name, the arguments' content
    and the code that computes it."""
    h = hashlib.sha256(_code_digest().encode())
    h.update(f"{fn.__module__}.{fn.__qualname__}".encode())
    _feed(h, args)
    return h.hexdigest()


def _encode(obj):
    if isinstance(obj, np.ndarray):
        return {"array": [float(x).hex() for x in obj.ravel()], "shape": list(obj.shape)}
    if isinstance(obj, float):
        return {"float": obj.hex()}
    if isinstance(obj, tuple):
        return {"tuple": [_encode(x) for x in obj]}
    raise TypeError(f"cannot store a {type(obj).__name__} in a memo")


def _decode(doc):
    if "array" in doc:
        flat = np.array([float.fromhex(x) for x in doc["array"]], dtype=float)
        return flat.reshape(doc["shape"])
    if "float" in doc:
        return float.fromhex(doc["float"])
    if "tuple" in doc:
        return tuple(_decode(x) for x in doc["tuple"])
    raise ValueError("not a memo result")


class Memo:
    """Results of deterministic calls kept as one small JSON file per call in ``folder``."""

    def __init__(self, folder: str) -> None:
        self.folder = folder

    def _path(self, k: str) -> str:
        return os.path.join(self.folder, f"{k}.json")

    def get(self, fn: Callable, args: tuple):
        """The stored result of ``fn(*args)``, or None if there is none (or it is unreadable)."""
        k = key(fn, args)
        try:
            with open(self._path(k)) as f:
                doc = json.load(f)
            if doc.get("key") != k:
                return None
            return _decode(doc["result"])
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            return None

    def put(self, fn: Callable, args: tuple, result) -> None:
        """Keep ``result`` as ``fn(*args)``'s (atomically: a killed write leaves no file)."""
        from telescale.io import write_json_atomic

        k = key(fn, args)
        write_json_atomic(
            self._path(k),
            {"key": k, "function": f"{fn.__module__}.{fn.__qualname__}", "result": _encode(result)},
        )
