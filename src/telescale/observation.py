"""What the scorer sees at one instant: plain values, no MuJoCo objects (numpy-free, even).

:func:`telescale.sensing.observe` makes an :class:`Observation` from a World; the scorer
(:mod:`telescale.scoring`) and anything replaying recorded observations need only this module.
"""

from __future__ import annotations

from dataclasses import dataclass

from telescale import board as B
from telescale.errors import ConfigError

__all__ = ["Observation", "PegObs", "RingObs"]


@dataclass(frozen=True)
class RingObs:
    """One ring at one instant.

    Attributes:
        name: ring name ("ring_front", "ring_back").
        holders: arms whose grasp holds it.
        strain: centreline strain (length / rest length - 1).
        touches_peg: the ring touched any peg since the last observation.
        threaded_on: the peg it is threaded on, or None.
        touches_board: the ring touched the board since the last observation.
    """

    name: str
    holders: frozenset[str]
    strain: float
    touches_peg: bool
    threaded_on: str | None
    touches_board: bool


@dataclass(frozen=True)
class PegObs:
    """One peg at one instant: top displacement from rest [m], tilt [rad], weld broken."""

    name: str
    displacement: float
    tilt: float
    broken: bool


@dataclass(frozen=True)
class Observation:
    """What the scorer sees at one instant (time in seconds)."""

    time: float
    instrument_peg: frozenset[tuple[str, str]]  # (arm, peg) pairs in contact
    instrument_ground: frozenset[str]  # arms touching the board
    rings: tuple[RingObs, ...]
    pegs: tuple[PegObs, ...]

    def to_dict(self) -> dict:
        """A JSON-ready dict (see :meth:`from_dict`)."""
        return {
            "t": self.time,
            "instrument_peg": sorted([a, p] for a, p in self.instrument_peg),
            "instrument_ground": sorted(self.instrument_ground),
            "rings": {
                r.name: {
                    "holders": sorted(r.holders),
                    "strain": r.strain,
                    "touches_peg": r.touches_peg,
                    "threaded_on": r.threaded_on,
                    "touches_board": r.touches_board,
                }
                for r in self.rings
            },
            "pegs": {
                p.name: {"displacement": p.displacement, "tilt": p.tilt, "broken": p.broken}
                for p in self.pegs
            },
        }

    @classmethod
    def from_dict(
        cls,
        d: dict,
        rings: tuple[str, ...] = B.RING_NAMES,
        pegs: tuple[str, ...] = B.PEG_NAMES,
    ) -> Observation:
        """Build from a dict; rings and pegs left out take resting defaults (unheld, unstrained,
        untouched, peg at rest). Unknown keys are an error."""
        extra = set(d) - {"t", "instrument_peg", "instrument_ground", "rings", "pegs"}
        if extra:
            raise ConfigError(
                f"observation keys {sorted(extra)} are invalid: expected t, "
                "instrument_peg, instrument_ground, rings, pegs"
            )
        ring_d = d.get("rings", {})
        peg_d = d.get("pegs", {})
        ring_obs = []
        for name in sorted(set(rings) | set(ring_d), key=lambda n: (n not in rings, n)):
            r = ring_d.get(name, {})
            ring_obs.append(
                RingObs(
                    name=name,
                    holders=frozenset(r.get("holders", ())),
                    strain=float(r.get("strain", 0.0)),
                    touches_peg=bool(r.get("touches_peg", False)),
                    threaded_on=r.get("threaded_on"),
                    touches_board=bool(r.get("touches_board", False)),
                )
            )
        peg_obs = []
        for name in sorted(set(pegs) | set(peg_d), key=lambda n: (n not in pegs, n)):
            p = peg_d.get(name, {})
            peg_obs.append(
                PegObs(
                    name=name,
                    displacement=float(p.get("displacement", 0.0)),
                    tilt=float(p.get("tilt", 0.0)),
                    broken=bool(p.get("broken", False)),
                )
            )
        return cls(
            time=float(d["t"]),
            instrument_peg=frozenset(tuple(x) for x in d.get("instrument_peg", ())),
            instrument_ground=frozenset(d.get("instrument_ground", ())),
            rings=tuple(ring_obs),
            pegs=tuple(peg_obs),
        )

    def ring(self, name: str) -> RingObs:
        """The ring called name."""
        for r in self.rings:
            if r.name == name:
                return r
        raise ConfigError(
            f"ring={name!r} is invalid: expected one of {[r.name for r in self.rings]}"
        )
