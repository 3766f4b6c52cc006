"""Resumable result folders: the one runner behind the study and the calibration pool.

A folder holds an identity file (``study.json``, ``pool.json``: what was asked for) and a JSONL
file of records, one finished trial a line. A line is written with one ``write`` on an
``O_APPEND`` file and fsynced, so a killed run (SIGKILL included) leaves at most a torn last line
with no newline; a rerun drops it and runs only the trials not yet recorded. Anything else that
is wrong with the folder (the identity file corrupt or another run's, a bad line anywhere, a
record without its key, a trial that is not part of the run) is refused with a one-line
:class:`~telescale.errors.ConfigError` naming the file and line, before anything is written.

Trials run in a local process pool (all cores by default) or on a Dask distributed cluster, with
the same trial function.
"""

from __future__ import annotations

import fnmatch
import json
import os
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from telescale.errors import ConfigError

__all__ = ["ResultFolder", "append_record", "execute", "load_records", "workers_or_cores"]


def _parse(path: str, data: bytes, key: str) -> list[dict]:
    records: list[dict] = []
    seen: dict[str, int] = {}
    for i, line in enumerate(data.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except (ValueError, UnicodeDecodeError):
            raise ConfigError(
                f"{path} line {i} is not a JSON record: repair or remove the file"
            ) from None
        if not isinstance(rec, dict) or not isinstance(rec.get(key), str):
            raise ConfigError(
                f"{path} line {i} is a record without its {key!r}: repair or remove it"
            )
        if rec[key] in seen:
            raise ConfigError(
                f"{path} line {i} records {key} {rec[key]!r} twice (line {seen[rec[key]]} too): "
                "remove the duplicate line"
            )
        seen[rec[key]] = i
        records.append(rec)
    return records


def workers_or_cores(workers: int | None) -> int:
    """``workers`` processes, or every core when not given."""
    return workers or os.cpu_count() or 1


def load_records(path: str, repair: bool = False, key: str = "key") -> list[dict]:
    """The records of a JSONL file (none if it does not exist). A torn last line (no newline) is
    left out, and with ``repair`` also cut from the file, but only once every other line has
    been read as a record: a bad line anywhere raises ConfigError and changes nothing."""
    if not os.path.exists(path):
        return []
    if not os.path.isfile(path):
        raise ConfigError(f"{path} is not a file")
    with open(path, "rb") as f:
        data = f.read()
    good_end = data.rfind(b"\n") + 1
    records = _parse(path, data[:good_end], key)
    if repair and good_end < len(data):  # torn tail from a killed run
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return records


def append_record(path: str, record: dict) -> None:
    """Append one record as one fsynced line."""
    line = (json.dumps(record, sort_keys=True, allow_nan=False) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def check_scheduler(address: str, timeout: float = 10.0) -> None:
    """ConfigError (one line) unless a Dask scheduler answers at ``address`` within ``timeout``
    seconds."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ConfigError(
            "--scheduler needs dask[distributed]: pip install -e '.[cluster]'"
        ) from None
    try:
        Client(address, timeout=f"{timeout:g}s").close()
    except Exception as e:  # noqa: BLE001 - every way of not reaching it is the same answer
        raise ConfigError(
            f"--scheduler {address!r} did not answer within {timeout:g} s ({type(e).__name__})"
        ) from None


def execute(
    run: Callable[[Any, float], dict],
    specs: Sequence,
    time_limit: float,
    workers: int | None = None,
    scheduler: str | None = None,
) -> Iterable[dict]:
    """``run(spec, time_limit)`` for every spec, yielding records as they finish: in this process
    with one worker, a process pool with more, or a Dask cluster at ``scheduler``."""
    if not specs:
        return
    from telescale.interrupt import Interrupted, requested

    def stopped(running: int) -> Interrupted:
        left = f"; {running} running trial(s) dropped, a rerun does them" if running else ""
        return Interrupted(f"{requested()}: stopped; every finished record is kept{left}")

    if scheduler:
        try:
            from dask.distributed import Client, as_completed
        except ImportError:
            raise ConfigError(
                "--scheduler needs dask[distributed]: pip install -e '.[cluster]'"
            ) from None
        with Client(scheduler, timeout="10s") as client:
            futures = [client.submit(run, s, time_limit, pure=False) for s in specs]
            for fut in as_completed(futures):
                if requested():
                    client.cancel(futures)
                    raise stopped(sum(not f.done() for f in futures))
                yield fut.result()
        return
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from telescale.interrupt import ignore_in_worker

    n = workers_or_cores(workers)
    if n == 1:
        for s in specs:
            record = run(s, time_limit)
            cut = record.get("status") == "interrupted"  # cut short by the signal: no record
            if not cut:
                yield record
            if requested():
                raise stopped(int(cut))
        return
    with ProcessPoolExecutor(max_workers=n, initializer=ignore_in_worker) as ex:
        order = {}
        for i, s in enumerate(specs):
            order[ex.submit(run, s, time_limit)] = i
        pending = set(order)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=order.__getitem__):
                yield fut.result()
            if requested() and pending:
                for fut in pending:
                    fut.cancel()
                running = sum(f.running() for f in pending)
                for proc in list(getattr(ex, "_processes", {}).values()):
                    proc.terminate()  # a running trial is minutes: its record is not waited for
                ex.shutdown(wait=False, cancel_futures=True)
                raise stopped(running)


class ResultFolder:
    """One resumable output folder.

    Args:
        path: the folder.
        identity_file: name of its identity file.
        identity: what this run is (JSON-ready); a folder holding another run is refused.
        records_file: name of its JSONL file.
        what: "study" or "pool", for messages.
        flag: the command-line flag that names the folder, for messages.
        same: compares (have, want) identities; default equality.
        allowed: glob patterns of everything the folder may hold besides its identity and
            records (None: anything); a folder holding anything else is refused.
    """

    def __init__(
        self,
        path: str,
        *,
        identity_file: str,
        identity: dict,
        records_file: str,
        what: str,
        flag: str = "--out",
        same: Callable[[dict, dict], bool] | None = None,
        allowed: tuple[str, ...] | None = None,
    ) -> None:
        self.path = path
        self.identity_path = os.path.join(path, identity_file)
        self.records_path = os.path.join(path, records_file)
        self.identity = identity
        self.what, self.flag = what, flag
        self._same = same or (lambda have, want: have == want)
        names = (os.path.basename(self.identity_path), os.path.basename(self.records_path))
        self.allowed = None if allowed is None else (*names, *allowed, ".tmp-*", ".probe-*")

    def check(self, specs: Sequence | None = None) -> list[dict]:
        """Validate the folder without writing anything; return its records. With ``specs``,
        every record must be one of them (same key and seed)."""
        from telescale.io import check_output_dir

        check_output_dir(self.flag, self.path)
        if self.allowed is not None and os.path.isdir(self.path):
            for name in sorted(os.listdir(self.path)):
                if not any(fnmatch.fnmatch(name, pat) for pat in self.allowed):
                    raise ConfigError(
                        f"{self.flag}={self.path!r} holds {name!r}, which is not this "
                        f"{self.what}'s: use a new {self.flag} (or an empty folder)"
                    )
        have = self._read_identity()
        if have is not None and not self._same(have, self.identity):
            diff = sorted(
                k for k in set(have) | set(self.identity) if have.get(k) != self.identity.get(k)
            )
            raise ConfigError(
                f"{self.flag}={self.path!r} holds another {self.what} ({self.identity_path} "
                f"differs in {diff}): use a new {self.flag}"
            )
        records = load_records(self.records_path)
        if records and have is None:
            raise ConfigError(
                f"{self.records_path} has records but no {os.path.basename(self.identity_path)}: "
                f"not a {self.what} folder this run can resume; use a new {self.flag}"
            )
        if specs is not None:
            seeds = {s.key: s.seed for s in specs}
            for i, r in enumerate(records, start=1):
                if seeds.get(r["key"]) != r.get("seed"):
                    raise ConfigError(
                        f"{self.records_path}: record {i} ({r['key']!r}) is not a trial of this "
                        f"{self.what}: use a new {self.flag}"
                    )
        return records

    def _read_identity(self) -> dict | None:
        p = self.identity_path
        if not os.path.exists(p):
            return None
        try:
            with open(p) as f:
                have = json.load(f)
        except (OSError, ValueError, UnicodeDecodeError):
            raise ConfigError(
                f"{p} is not a readable JSON file: repair it or use a new {self.flag}"
            ) from None
        if not isinstance(have, dict):
            raise ConfigError(
                f"{p} is not a {self.what} identity (a JSON object): use a new {self.flag}"
            )
        return have

    def run(
        self,
        run: Callable[[Any, float], dict],
        specs: Sequence,
        time_limit: float,
        *,
        workers: int | None = None,
        scheduler: str | None = None,
        progress: Callable[[int, int, dict], None] | None = None,
        check_specs: bool = True,
    ) -> list[dict]:
        """Check the folder, claim it, run the specs not yet recorded (in the order given),
        appending each record as it finishes; return every record in the file."""
        from telescale.io import write_json_atomic

        records = self.check(specs if check_specs else None)
        if scheduler:
            check_scheduler(scheduler)  # reached before anything is written
        os.makedirs(self.path, exist_ok=True)
        if not os.path.exists(self.identity_path):
            write_json_atomic(self.identity_path, self.identity)
        load_records(self.records_path, repair=True)
        done = {r["key"] for r in records}
        todo = [s for s in specs if s.key not in done]
        total, finished = len(done) + len(todo), len(done)
        for record in execute(run, todo, time_limit, workers, scheduler):
            append_record(self.records_path, record)
            finished += 1
            if progress is not None:
                progress(finished, total, record)
        return load_records(self.records_path)
