"""Ending a trial or a study cleanly on SIGINT or SIGTERM.

Inside :func:`interruptible`, the first SIGINT (Ctrl-C) or SIGTERM sets a flag instead of raising:
the trial loops (:func:`telescale.trial.run_trial`, :func:`telescale.live.run_paced`) look at it
after every block or tick and end the trial there with status ``interrupted``, so the command can
write its JSON, its log and the master recording up to that tick; a study stops taking trials and
keeps every record already written. A second signal raises :class:`KeyboardInterrupt` at once,
for a program that does not stop. Outside :func:`interruptible` nothing changes.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

__all__ = ["EXIT_STATUS", "Interrupted", "interruptible", "requested"]

EXIT_STATUS = 130  # 128 + SIGINT, as a shell reports a program ended by Ctrl-C
_NAMES = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}
_state: dict[str, str | None] = {"signal": None}


class Interrupted(Exception):
    """A run stopped by a signal; ``str()`` is the one line to show."""


def requested() -> str | None:
    """The name of the signal that asked the run to stop (None: carry on)."""
    return _state["signal"]


def _handler(signum, frame) -> None:
    if _state["signal"] is not None:
        raise KeyboardInterrupt
    _state["signal"] = _NAMES.get(signum, str(signum))


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """SIGINT and SIGTERM set the stop flag while inside (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in _NAMES}
    _state["signal"] = None
    for s in _NAMES:
        signal.signal(s, _handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        _state["signal"] = None


def ignore_in_worker() -> None:
    """A worker process's initializer: the parent decides what a signal does."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
