"""The paper's Table 1 weighted error, scored automatically from a stream of Observations.

A pure state machine (numpy only, no MuJoCo): feed it :class:`~telescale.observation.Observation`\\ s in
time order with :meth:`Scorer.update`, then :meth:`Scorer.finish` at the trial's end.

Rules (Richter, Orosco, Yip, Table 1):

============== ====================== ======================================================
kind           weight                 an episode is
============== ====================== ======================================================
touch_peg      1                      an instrument starts touching a peg (per arm and peg)
touch_ground   2                      an instrument starts touching the board (per arm)
stretch_handoff 2, +4 per extra second strain above the threshold while both arms hold the ring
drop_ring      3                      a ring no instrument holds, not threaded, touches the
                                      board; once per drop (re-armed when it is held again)
stretch_on_peg 4, +4 per extra second strain above the threshold while a held ring touches a peg
move_peg       10                     a peg's top displaced over 2 mm or tilted over 5 degrees
knock_down_peg 20                     a peg's weld breaks or it tilts over 45 degrees; replaces
                                      the move_peg episode it grows out of
============== ====================== ======================================================

- An episode spans from the first to the last observation at which its condition holds.
- "Per additional second": an episode of duration T > 1 s adds 4 * ceil(T - 1 s); durations within
  1 ns of a whole second count as that second (0.6 s on a peg scores 4, 1.5 s scores 8, 2.5 s
  scores 12; 1.4 s during hand-off scores 6).
- Contact and peg-move episodes closer than ``merge_gap`` (0.1 s) to the previous one of the same
  kind and subject are that episode continued (contact flicker is not double counted).
- Stretch has hysteresis: it starts above ``stretch_threshold`` and ends when the strain falls below
  80 % of it. Its kind is fixed when it starts: on a peg if the held ring touches a peg, during
  hand-off if both arms hold it. It also ends when what made it that kind ends: a stretch on a peg
  when the ring has touched no peg for ``merge_gap`` (or nobody holds it), a hand-off stretch when
  fewer than two arms hold the ring. A ring carried by one arm away from the pegs is not stretched
  on a peg however strained it is, whether the stretch would start there or carry on into it.
- A touch that moves or knocks down the peg it touches is scored as that move_peg or knock_down_peg
  alone: a touch_peg episode on a peg that overlaps (within ``merge_gap``) a move or knock-down of
  the same peg is absorbed into it.
- Episodes still open when the trial ends are closed at the end time.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

from telescale import board as B
from telescale.errors import ConfigError, require, require_positive
from telescale.observation import Observation

__all__ = [
    "EXTRA_PER_SECOND",
    "KINDS",
    "STRETCH_THRESHOLD",
    "WEIGHTS",
    "Episode",
    "Scorer",
    "ScoringConfig",
    "score_stream",
]

# Strain above which a ring counts as stretched. Measured in the scene (tests/test_world.py): a
# ring at rest < 0.01 %, carried cleanly <= 0.4 %, held by both arms during a clean hand-off
# <= 0.5 %; pulled 20 mm sideways on its peg 5-16 %, pulled apart by both arms > 5 %. 2 % sits four
# times above clean handling and well below any real pull. One grasp strains it more: jaws that
# pinch the ring where its closure joins pry the junction open by about 0.5 mm, 1.6-1.7 % while
# carried (round 14's p43), inside the hysteresis band; hence a stretch also ends with its kind's
# condition (off the peg, or no longer held by both arms), not with the strain alone.
STRETCH_THRESHOLD = 0.02

WEIGHTS = {
    "touch_peg": 1,
    "touch_ground": 2,
    "stretch_handoff": 2,
    "drop_ring": 3,
    "stretch_on_peg": 4,
    "move_peg": 10,
    "knock_down_peg": 20,
}
KINDS = tuple(WEIGHTS)
EXTRA_PER_SECOND = 4
_STRETCH = ("stretch_handoff", "stretch_on_peg")


@dataclass(frozen=True, kw_only=True)
class ScoringConfig:
    """Thresholds of the Table 1 rules.

    Attributes:
        stretch_threshold: strain above which a held ring is stretched.
        stretch_release: fraction of the threshold below which a stretch ends (hysteresis).
        merge_gap: episodes of one kind and subject closer than this [s] are one.
        move_displacement: peg-top displacement [m] that counts as moving a peg.
        move_tilt: peg tilt [rad] that counts as moving a peg.
        knock_tilt: peg tilt [rad] that counts as knocking it down.
    """

    stretch_threshold: float = STRETCH_THRESHOLD
    stretch_release: float = 0.8
    merge_gap: float = 0.1
    move_displacement: float = 0.002
    move_tilt: float = math.radians(5.0)
    knock_tilt: float = math.radians(45.0)
    arms: tuple[str, ...] = B.ARMS
    pegs: tuple[str, ...] = B.PEG_NAMES
    rings: tuple[str, ...] = B.RING_NAMES

    def __post_init__(self) -> None:
        require_positive("stretch_threshold", self.stretch_threshold)
        require(0 < self.stretch_release <= 1, "stretch_release", self.stretch_release, "in (0, 1]")
        require(self.merge_gap >= 0, "merge_gap", self.merge_gap, ">= 0")
        require_positive("move_displacement", self.move_displacement)
        require_positive("move_tilt", self.move_tilt)
        require(self.knock_tilt > self.move_tilt, "knock_tilt", self.knock_tilt, "> move_tilt")


@dataclass(frozen=True)
class Episode:
    """One scored error: its kind, what it concerns, when, and its weight."""

    kind: str
    subject: str  # "left/peg_front_left", "right", "ring_front", "peg_back_right", ...
    start: float
    end: float
    weight: int

    @property
    def duration(self) -> float:
        """end - start [s]."""
        return self.end - self.start

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return {
            "kind": self.kind,
            "subject": self.subject,
            "start": self.start,
            "end": self.end,
            "weight": self.weight,
        }


def stretch_weight(kind: str, duration: float) -> int:
    """Weight of a stretch episode: base + 4 * ceil(T - 1 s) for T > 1 s."""
    extra = duration - 1.0
    n = math.ceil(extra - 1e-9) if extra > 1e-9 else 0
    return WEIGHTS[kind] + EXTRA_PER_SECOND * n


@dataclass
class _Open:
    kind: str
    subject: str
    start: float
    end: float
    open: bool = True
    absorbed: bool = False

    def weight(self) -> int:
        if self.kind in _STRETCH:
            return stretch_weight(self.kind, self.end - self.start)
        return WEIGHTS[self.kind]


@dataclass
class _RingState:
    stretch: _Open | None = None
    peg_seen: float = -math.inf  # when the ring last touched a peg
    dropped: bool = False
    drop: _Open | None = None


@dataclass
class _PegState:
    move: _Open | None = None
    knocked: bool = False


@dataclass
class Scorer:
    """Turns a time-ordered stream of Observations into Table 1 error episodes."""

    config: ScoringConfig = field(default_factory=ScoringConfig)

    def __post_init__(self) -> None:
        self._episodes: list[_Open] = []
        self._last: dict[tuple[str, str], _Open] = {}  # latest contact/move episode per key
        self._rings = {r: _RingState() for r in self.config.rings}
        self._pegs = {p: _PegState() for p in self.config.pegs}
        self._time: float | None = None
        self._finished = False

    # -- input ----------------------------------------------------------------------------------

    def update(self, obs: Observation) -> list[Episode]:
        """Consume one observation; return the episodes that started with it."""
        if self._finished:
            raise ConfigError("Scorer.update after finish: start a new Scorer")
        self._validate(obs)
        t = obs.time
        self._time = t
        before = len(self._episodes)
        for arm, peg in obs.instrument_peg:
            self._contact("touch_peg", f"{arm}/{peg}", t)
        for arm in obs.instrument_ground:
            self._contact("touch_ground", arm, t)
        active = {f"{a}/{p}" for a, p in obs.instrument_peg} | set(obs.instrument_ground)
        for (kind, subject), ep in self._last.items():
            if ep.open and kind in ("touch_peg", "touch_ground") and subject not in active:
                ep.open = False
        for ring in obs.rings:
            self._ring(ring, t)
        for peg in obs.pegs:
            self._peg(peg, t)
        self._absorb_touches()
        return [self._freeze(e) for e in self._episodes[before:] if not e.absorbed]

    def _absorb_touches(self) -> None:
        gap = self.config.merge_gap
        for st_name, st in self._pegs.items():
            mv = st.move
            if mv is None:
                continue
            suffix = "/" + st_name
            for ep in self._episodes:
                if (
                    ep.kind == "touch_peg"
                    and not ep.absorbed
                    and ep.subject.endswith(suffix)
                    and ep.start <= mv.end + gap
                    and ep.end >= mv.start - gap
                ):
                    ep.absorbed = True

    def _validate(self, obs: Observation) -> None:
        t = obs.time
        if not isinstance(t, int | float) or not math.isfinite(t):
            raise ConfigError(f"observation time={t!r} is invalid: expected a finite number")
        if self._time is not None and t < self._time:
            raise ConfigError(
                f"observation time={t!r} is invalid: the stream went back in time "
                f"(previous {self._time!r})"
            )
        cfg = self.config
        for arm, peg in obs.instrument_peg:
            if arm not in cfg.arms:
                raise ConfigError(f"arm={arm!r} is invalid: expected one of {list(cfg.arms)}")
            if peg not in cfg.pegs:
                raise ConfigError(f"peg={peg!r} is invalid: expected one of {list(cfg.pegs)}")
        for arm in obs.instrument_ground:
            if arm not in cfg.arms:
                raise ConfigError(f"arm={arm!r} is invalid: expected one of {list(cfg.arms)}")
        for r in obs.rings:
            if r.name not in cfg.rings:
                raise ConfigError(f"ring={r.name!r} is invalid: expected one of {list(cfg.rings)}")
            if not math.isfinite(r.strain):
                raise ConfigError(
                    f"strain={r.strain!r} of {r.name} is invalid: expected a finite number"
                )
            for arm in r.holders:
                if arm not in cfg.arms:
                    raise ConfigError(f"arm={arm!r} is invalid: expected one of {list(cfg.arms)}")
            if r.threaded_on is not None and r.threaded_on not in cfg.pegs:
                raise ConfigError(
                    f"peg={r.threaded_on!r} is invalid: expected one of {list(cfg.pegs)}"
                )
        for p in obs.pegs:
            if p.name not in cfg.pegs:
                raise ConfigError(f"peg={p.name!r} is invalid: expected one of {list(cfg.pegs)}")
            if not (math.isfinite(p.displacement) and math.isfinite(p.tilt)):
                raise ConfigError(
                    f"peg {p.name} displacement={p.displacement!r}, tilt={p.tilt!r} is invalid: "
                    "expected finite numbers"
                )

    def _new(self, kind: str, subject: str, t: float) -> _Open:
        ep = _Open(kind, subject, t, t)
        self._episodes.append(ep)
        return ep

    def _contact(self, kind: str, subject: str, t: float) -> None:
        """Contact (or peg-move) seen at t: extend, merge with the previous, or start."""
        key = (kind, subject)
        ep = self._last.get(key)
        if ep is not None and (ep.open or t - ep.end < self.config.merge_gap):
            ep.end = t
            ep.open = True
        else:
            self._last[key] = self._new(kind, subject, t)

    def _ring(self, r, t: float) -> None:
        st = self._rings[r.name]
        cfg = self.config
        held = bool(r.holders)
        if r.touches_peg:
            st.peg_seen = t
        # Stretch, with hysteresis; its kind is fixed at its start and ends with its condition.
        if st.stretch is not None:
            strained = held and r.strain >= cfg.stretch_release * cfg.stretch_threshold
            if st.stretch.kind == "stretch_on_peg":
                # Off the peg for less than merge_gap is a flicker: the episode goes on, but only
                # an observation on the peg extends it.
                going = strained and t - st.peg_seen <= cfg.merge_gap
                if going and r.touches_peg:
                    st.stretch.end = t
            else:
                going = strained and len(r.holders) >= 2
                if going:
                    st.stretch.end = t
            if not going:
                st.stretch.open = False
                st.stretch = None
        if st.stretch is None and held and r.strain > cfg.stretch_threshold:
            kind = None
            if r.touches_peg:
                kind = "stretch_on_peg"
            elif len(r.holders) >= 2:
                kind = "stretch_handoff"
            if kind is not None:
                st.stretch = self._new(kind, r.name, t)
        # Drops: once per drop, re-armed when the ring is held again.
        if held:
            if st.drop is not None:
                st.drop.open = False
                st.drop = None
            st.dropped = False
        elif not st.dropped and r.threaded_on is None and r.touches_board:
            st.dropped = True
            st.drop = self._new("drop_ring", r.name, t)
        elif st.drop is not None:
            st.drop.end = t

    def _peg(self, p, t: float) -> None:
        st = self._pegs[p.name]
        cfg = self.config
        if st.knocked:
            return
        knocked = p.broken or p.tilt > cfg.knock_tilt
        moved = p.displacement > cfg.move_displacement or p.tilt > cfg.move_tilt
        key = ("move_peg", p.name)
        if knocked:
            st.knocked = True
            ep = self._last.get(key)
            if ep is not None and (ep.open or t - ep.end < cfg.merge_gap):
                ep.kind = "knock_down_peg"  # replaces the move it grew out of
                ep.end = t
                ep.open = True
            else:
                ep = self._new("knock_down_peg", p.name, t)
                self._last[key] = ep
            st.move = ep
        elif moved:
            self._contact("move_peg", p.name, t)
            st.move = self._last[key]
        elif st.move is not None:
            st.move.open = False
            st.move = None

    # -- output ---------------------------------------------------------------------------------

    def finish(self, end_time: float | None = None) -> list[Episode]:
        """Close the episodes still open at ``end_time`` (default: the last observation's time)."""
        end = self._time if end_time is None else float(end_time)
        if end is None:
            end = 0.0
        if self._time is not None and end < self._time:
            raise ConfigError(f"end_time={end_time!r} is invalid: before the last observation")
        for st in self._rings.values():
            ep = st.stretch
            if ep is not None and ep.kind == "stretch_on_peg" and st.peg_seen != self._time:
                ep.open = False  # off its peg at the end: it ended on the peg, not at the end
        for ep in self._episodes:
            if ep.open:
                ep.end = end
                ep.open = False
        self._finished = True
        return self.episodes

    @property
    def episodes(self) -> list[Episode]:
        """Every scored episode so far, in order of start."""
        return [self._freeze(e) for e in self._episodes if not e.absorbed]

    @property
    def weighted_error(self) -> int:
        """Sum of the scored episodes' weights."""
        return sum(e.weight() for e in self._episodes if not e.absorbed)

    def counts(self) -> dict[str, int]:
        """Scored episodes per kind (every kind listed)."""
        c = Counter(e.kind for e in self._episodes if not e.absorbed)
        return {k: c.get(k, 0) for k in KINDS}

    @staticmethod
    def _freeze(e: _Open) -> Episode:
        return Episode(e.kind, e.subject, e.start, e.end, e.weight())


def score_stream(
    observations, end_time: float | None = None, config: ScoringConfig | None = None
) -> tuple[int, list[Episode]]:
    """Score a whole stream: (weighted error, episodes)."""
    scorer = Scorer(config or ScoringConfig())
    for obs in observations:
        scorer.update(obs)
    episodes = scorer.finish(end_time)
    return scorer.weighted_error, episodes
