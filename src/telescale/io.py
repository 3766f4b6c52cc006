"""Atomic file output: results appear whole or not at all."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator

__all__ = ["atomic_path", "claim_json", "write_json_atomic"]


@contextlib.contextmanager
def atomic_path(path: str, suffix: str = "") -> Iterator[str]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path`` (mode 0644 less
    the umask), on error it is removed and ``path`` is left as it was."""
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        dir=directory, prefix=".tmp-", suffix=suffix or os.path.splitext(path)[1]
    )
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o644 & ~umask)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_json_atomic(path: str, payload: dict) -> None:
    """Write JSON to path through a temporary file and a rename (never a torn file)."""
    with atomic_path(path, ".json") as tmp, open(tmp, "w") as f:
        json.dump(payload, f, indent=2, sort_keys=True)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())


def claim_json(path: str, payload: dict) -> dict | None:
    """The document already at path, for the caller to compare with ``payload``; if there is
    none, write ``payload`` there (atomically) and return None. An output folder's identity file
    is claimed this way, so that a rerun resumes only the same study or pool."""
    if os.path.exists(path):
        with open(path) as f:
            return json.load(f)
    write_json_atomic(path, payload)
    return None
