"""Replay a recorded master trajectory from CSV.

Columns (header required, any order): ``t`` [s], ``arm`` (left or right), ``x``, ``y``, ``z`` [m,
master frame], ``jaw`` [rad]; optionally ``qw``, ``qx``, ``qy``, ``qz`` (orientation, one to one to
the tool; default: the tool's starting orientation) and ``clutch`` (0 or 1). Rows of one arm must
have non-decreasing ``t``. Between rows, positions and jaw are interpolated linearly (orientation
taken from the earlier row); before the first row and after the last an arm holds its nearest row.
The replay is done after its last row.
"""

from __future__ import annotations

import csv
import functools
import math
from pathlib import Path

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError
from telescale.operator.base import BlockCommands, MasterCommand, Operator, Percept

__all__ = ["ReplayOperator", "from_spec", "load_master_csv"]

MAX_POSITION = 1.0  # m from the master frame's origin, as a master packet (telescale.live.packets)
JAW_RANGE = (-math.pi, math.pi)  # rad, as a master packet

REQUIRED = ("t", "arm", "x", "y", "z", "jaw")
QUAT = ("qw", "qx", "qy", "qz")
_NUMERIC = ("t", "x", "y", "z", "jaw", *QUAT, "clutch")  # the columns read as numbers


def load_master_csv(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Parse and validate a master CSV; per arm arrays t (N,), pos (N, 3), jaw (N,), quat, clutch.
    A file is parsed once while it stays the same (path, size and modification time): the command
    line's check and the trial's operator read one parse (read-only arrays)."""
    path = Path(path)
    try:
        st = path.stat()
    except OSError as e:
        raise ConfigError(
            f"master file {str(path)!r} cannot be read: {e.__class__.__name__}"
        ) from None
    return _load_cached(str(path.resolve()), st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=4)
def _load_cached(path: str, size: int, mtime_ns: int) -> dict[str, dict[str, np.ndarray]]:
    tracks = _parse_master_csv(Path(path))
    for tr in tracks.values():
        for a in tr.values():
            a.setflags(write=False)
    return tracks


def _parse_master_csv(path: Path) -> dict[str, dict[str, np.ndarray]]:
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(
            f"master file {str(path)!r} cannot be read: {e.__class__.__name__}"
        ) from None
    fast = _parse_columns(text)
    return fast if fast is not None else _parse_rows(path, text)


def _track(a: np.ndarray) -> dict[str, np.ndarray]:
    """One arm's arrays from its table of rows (t, x, y, z, jaw, qw, qx, qy, qz, clutch)."""
    return {
        "t": a[:, 0],
        "pos": a[:, 1:4],
        "jaw": a[:, 4],
        "quat": a[:, 5:9],
        "clutch": a[:, 9] > 0.5,
    }


def _columns_numpy(text: str) -> tuple[list[str], list[str], dict[str, np.ndarray]] | None:
    """The header, the arm field of every row and the numeric columns, with NumPy's C reader
    (Python's float on every field, about three times faster than the csv module); None for a
    file it does not take as the csv module would (quotes, an empty or ragged field)."""
    if '"' in text:
        return None
    head, _, body = text.partition("\n")
    header = head.rstrip("\r").split(",")
    if "arm" not in header or len(set(header)) != len(header):
        return None
    lines = [line for line in body.splitlines() if line]
    commas = len(header) - 1
    if not lines or any(line.count(",") != commas for line in lines):
        return None
    arm = header.index("arm")
    numeric = [header.index(c) for c in _NUMERIC if c in header]
    try:
        table = np.loadtxt(
            lines, delimiter=",", usecols=numeric, dtype=float, comments=None, ndmin=2
        )
    except ValueError:
        return None
    arms = [line.split(",", arm + 1)[arm] for line in lines]
    return header, arms, {header[i]: table[:, k] for k, i in enumerate(numeric)}


def _columns_csv(text: str) -> tuple[list[str], list[str], dict[str, np.ndarray]] | None:
    """:func:`_columns_numpy` with the csv module, for what NumPy's reader does not take."""
    rows = [r for r in csv.reader(text.splitlines()) if r]
    if len(rows) < 2:
        return None
    header, body = rows[0], rows[1:]
    if len(set(header)) != len(header) or any(len(r) != len(header) for r in body):
        return None
    if "arm" not in header:
        return None
    cols = dict(zip(header, zip(*body, strict=True), strict=True))
    try:
        values = {
            c: np.array([0.0 if x == "" else float(x) for x in cols[c]])
            if c == "clutch"
            else np.array(list(map(float, cols[c])))
            for c in _NUMERIC
            if c in cols
        }
    except ValueError:
        return None
    return header, list(cols["arm"]), values


def _parse_columns(text: str) -> dict[str, dict[str, np.ndarray]] | None:
    """The common case, column by column: a file whose every check passes gives what
    :func:`_parse_rows` gives, value for value (Python's float on every field, the same sums);
    anything it does not take as it is (a bad value, a ragged row, a repeated column) is None,
    and the row-by-row parser says exactly what is wrong."""
    got = _columns_numpy(text) or _columns_csv(text)
    if got is None:
        return None
    header, arm_field, col = got  # both readers refuse a repeated column
    if any(c not in header for c in REQUIRED):
        return None
    has_q = all(c in header for c in QUAT)
    if any(c in header for c in QUAT) and not has_q:
        return None
    n = len(arm_field)
    arms = np.array([a.strip() for a in arm_field])
    v = {c: col[c] for c in ("t", "x", "y", "z", "jaw")}
    q = [col[c] for c in QUAT] if has_q else None
    clutch = col["clutch"] if "clutch" in col else np.zeros(n)
    every = [*v.values(), *(q or []), clutch]
    ok = np.isin(arms, B.ARMS).all() and all(np.isfinite(a).all() for a in every)
    ok = ok and all((np.abs(v[c]) <= MAX_POSITION).all() for c in ("x", "y", "z"))
    ok = ok and ((v["jaw"] >= JAW_RANGE[0]) & (v["jaw"] <= JAW_RANGE[1])).all()
    ok = ok and ((v["t"] >= 0) & (v["t"] <= 36_000)).all()
    if has_q:
        with np.errstate(over="ignore", invalid="ignore"):  # a huge value fails the check below
            norm = np.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
        ok = ok and (np.abs(norm - 1.0) <= 1e-3).all()
    ok = ok and np.isin(clutch, (0.0, 1.0)).all()
    if not ok:
        return None
    nan = np.full(n, math.nan)
    table = np.column_stack([v["t"], v["x"], v["y"], v["z"], v["jaw"], *(q or [nan] * 4), clutch])
    out = {}
    for arm in B.ARMS:
        a = table[arms == arm]
        if not len(a):
            continue
        if (np.diff(a[:, 0]) < 0).any():
            return None
        out[arm] = _track(a)
    return out or None


def _parse_rows(path: Path, text: str) -> dict[str, dict[str, np.ndarray]]:
    """Row by row, with the line and the reason of the first thing wrong."""
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ConfigError(
            f"master file {str(path)!r} lacks columns {missing}: expected t, arm, x, y, z, jaw "
            "(and optionally qw, qx, qy, qz, clutch)"
        )
    has_q = all(c in header for c in QUAT)
    if any(c in header for c in QUAT) and not has_q:
        raise ConfigError(
            f"master file {str(path)!r} has part of qw, qx, qy, qz: give all four or none"
        )
    rows: dict[str, list] = {a: [] for a in B.ARMS}
    for line, row in enumerate(reader, start=2):
        arm = (row.get("arm") or "").strip()
        if arm not in rows:
            raise ConfigError(
                f"{path.name} line {line}: arm={arm!r} is invalid: expected left or right"
            )
        try:
            vals = [float(row[c]) for c in ("t", "x", "y", "z", "jaw")]
            q = [float(row[c]) for c in QUAT] if has_q else [math.nan] * 4
            clutch = float(row["clutch"]) if row.get("clutch") not in (None, "") else 0.0
        except (TypeError, ValueError):
            raise ConfigError(f"{path.name} line {line}: a value is not a number") from None
        if not all(math.isfinite(v) for v in vals + ([*q] if has_q else []) + [clutch]):
            raise ConfigError(f"{path.name} line {line}: values must be finite")
        for name, v in zip(("x", "y", "z"), vals[1:4], strict=True):
            if abs(v) > MAX_POSITION:
                raise ConfigError(
                    f"{path.name} line {line}: {name}={v!r} is beyond {MAX_POSITION:g} m of the "
                    "master frame's origin"
                )
        if not JAW_RANGE[0] <= vals[4] <= JAW_RANGE[1]:
            raise ConfigError(f"{path.name} line {line}: jaw={vals[4]!r} is beyond +-pi rad")
        if not 0 <= vals[0] <= 36_000:
            raise ConfigError(f"{path.name} line {line}: t={vals[0]!r} is not 0 to 36000 s")
        if has_q and abs(math.sqrt(sum(v * v for v in q)) - 1.0) > 1e-3:
            raise ConfigError(f"{path.name} line {line}: quaternion {q} is not unit length")
        if clutch not in (0.0, 1.0):
            raise ConfigError(
                f"{path.name} line {line}: clutch={clutch!r} is invalid: expected 0 or 1"
            )
        if rows[arm] and vals[0] < rows[arm][-1][0]:
            raise ConfigError(
                f"{path.name} line {line}: t={vals[0]!r} goes back in time for arm {arm}"
            )
        rows[arm].append((*vals, *q, clutch))
    if not any(rows.values()):
        raise ConfigError(f"master file {str(path)!r} has no rows")
    out = {}
    for arm, r in rows.items():
        if not r:
            continue
        out[arm] = _track(np.array(r, dtype=float))
    return out


class ReplayOperator(Operator):
    """Drive the masters from a recorded trajectory (a person's recording or a scripted motion)."""

    def __init__(self, path: str | Path, initial_quat: dict[str, np.ndarray] | None = None) -> None:
        self.path = Path(path)
        self.tracks = load_master_csv(self.path)
        self._q0 = initial_quat or {}
        self.end = max(float(tr["t"][-1]) for tr in self.tracks.values())
        self._t = 0.0

    def reset(self, percept: Percept) -> dict[str, MasterCommand]:
        """Start at the recording's first rows."""
        return self.act(0.0, percept)

    def act(self, t: float, percept: Percept) -> dict[str, MasterCommand]:
        """Interpolated master poses at time t."""
        self._t = t
        out = {}
        ident = np.array([1.0, 0.0, 0.0, 0.0])
        for arm in B.ARMS:
            tr = self.tracks.get(arm)
            q0 = self._q0.get(arm, ident)
            if tr is None:
                out[arm] = MasterCommand(np.zeros(3), q0, 0.6, False)
                continue
            ts = tr["t"]
            i = int(np.searchsorted(ts, t, side="right")) - 1
            if i < 0:
                i, frac = 0, 0.0
            elif i >= len(ts) - 1:
                i, frac = len(ts) - 1, 0.0
            else:
                span = ts[i + 1] - ts[i]
                frac = (t - ts[i]) / span if span > 0 else 0.0
            j = min(i + 1, len(ts) - 1)
            pos = tr["pos"][i] + (tr["pos"][j] - tr["pos"][i]) * frac
            jaw = float(tr["jaw"][i] + (tr["jaw"][j] - tr["jaw"][i]) * frac)
            quat = tr["quat"][i] if np.isfinite(tr["quat"][i]).all() else q0
            out[arm] = MasterCommand(pos, quat, jaw, bool(tr["clutch"][i]))
        return out

    def act_block(self, ts: np.ndarray, percept):
        """:meth:`act` at every time of ``ts`` at once, the same arithmetic element by element
        (so the same bits), stopping after the first tick past the recording's end."""
        ts = np.asarray(ts, dtype=float)
        past = np.flatnonzero(ts > self.end)
        n = int(past[0]) + 1 if len(past) else len(ts)
        ts = ts[:n]
        if n:
            self._t = float(ts[-1])
        ident = np.array([1.0, 0.0, 0.0, 0.0])
        out = {}
        for arm in B.ARMS:
            tr = self.tracks.get(arm)
            q0 = np.asarray(self._q0.get(arm, ident), dtype=float)
            if tr is None:
                out[arm] = BlockCommands(
                    np.zeros((n, 3)), np.tile(q0, (n, 1)), np.full(n, 0.6), np.zeros(n, bool)
                )
                continue
            rows = tr["t"]
            i = np.searchsorted(rows, ts, side="right") - 1
            inside = (i >= 0) & (i < len(rows) - 1)
            i = np.clip(i, 0, len(rows) - 1)
            j = np.minimum(i + 1, len(rows) - 1)
            span = rows[j] - rows[i]
            frac = np.zeros(n)
            live = inside & (span > 0)
            frac[live] = (ts[live] - rows[i[live]]) / span[live]
            pos = tr["pos"][i] + (tr["pos"][j] - tr["pos"][i]) * frac[:, None]
            jaw = tr["jaw"][i] + (tr["jaw"][j] - tr["jaw"][i]) * frac
            quat = tr["quat"][i].copy()
            bad = ~np.isfinite(quat).all(axis=1)
            quat[bad] = q0
            out[arm] = BlockCommands(pos, quat, jaw, tr["clutch"][i].copy())
        return n, out

    def done(self) -> bool:
        """True after the last recorded row."""
        return self._t > self.end

    @property
    def phase(self) -> str:
        """Progress through the recording."""
        return f"replay {min(self._t, self.end):.1f}/{self.end:.1f} s"


def from_spec(spec, env) -> ReplayOperator:
    """The replay operator of a trial (the ``replay`` entry of
    :mod:`telescale.operator.registry`)."""
    return ReplayOperator(
        spec.master_file, initial_quat={a: env.world.down_quat() for a in env.world.arm_names}
    )
