"""Atomic file output: results appear whole or not at all."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator

__all__ = [
    "atomic_path",
    "check_output_dir",
    "check_output_file",
    "claim_json",
    "write_json_atomic",
]


def _probe(flag: str, path: str, parent: str) -> None:
    """Raise ConfigError unless a file can be created where ``path`` will be written: the nearest
    existing ancestor of ``parent`` must be a folder in which a file can really be made (a probe
    file, removed at once; permission bits alone say nothing for root or a read-only mount)."""
    from telescale.errors import ConfigError

    anc = parent
    while not os.path.exists(anc):
        up = os.path.dirname(anc)
        if up == anc:
            break
        anc = up
    if not os.path.isdir(anc):
        raise ConfigError(f"{flag}={path!r} is invalid: {anc!r} is a file, not a folder")
    try:
        fd, probe = tempfile.mkstemp(dir=anc, prefix=".probe-")
    except OSError as e:
        raise ConfigError(
            f"{flag}={path!r} is not writable: cannot create a file in {anc!r} ({e.strerror})"
        ) from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(flag: str, path: str) -> None:
    """Raise ConfigError (one line, naming the flag) unless ``path`` can be written as a file:
    checked before any simulation, so a bad path costs nothing and overwrites nothing."""
    from telescale.errors import ConfigError

    full = os.path.abspath(path)
    if not path or path.endswith(os.sep):
        raise ConfigError(f"{flag}={path!r} is invalid: expected a file path, not a folder")
    if os.path.isdir(full):
        raise ConfigError(f"{flag}={path!r} is a folder: expected a file path")
    _probe(flag, path, os.path.dirname(full))


def check_output_dir(flag: str, path: str) -> None:
    """Raise ConfigError unless ``path`` is a folder, or can be made one, that files can be
    written into."""
    from telescale.errors import ConfigError

    if not isinstance(path, str) or not path.strip():
        raise ConfigError(f"{flag}={path!r} is invalid: expected a folder's path")
    full = os.path.abspath(path)
    if os.path.exists(full) and not os.path.isdir(full):
        raise ConfigError(f"{flag}={path!r} is a file: expected a folder")
    _probe(flag, path, full)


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
        json.dump(payload, f, indent=2, sort_keys=True, allow_nan=False)  # strict JSON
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
