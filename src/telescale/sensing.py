"""Turn the World's state into an :class:`Observation`: plain values, no MuJoCo objects.

Contacts are the ones :meth:`World.step` saw since the previous observation (so a flicker between
two observations is not lost). Only an instrument's own geoms count as the instrument touching
something: a held ring that touches a peg is the ring's contact, not the instrument's.

"Threaded" is geometric: the ring's loop, projected on the board plane, winds once around the peg's
axis, and the whole ring lies below the peg's top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from telescale import board as B
from telescale.errors import ConfigError

__all__ = [
    "Observation",
    "PegObs",
    "RingObs",
    "observe",
    "ring_view",
    "threaded_on",
    "winding_number",
]

_BOARD, _PEG, _RING, _INSTRUMENT = 1, 2, 3, 4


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
        rings: tuple[str, ...] = ("ring_front", "ring_back"),
        pegs: tuple[str, ...] = (
            "peg_front_left",
            "peg_back_left",
            "peg_front_right",
            "peg_back_right",
        ),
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


def winding_number(points_xy: np.ndarray, centre_xy: np.ndarray) -> float:
    """Winding number of a closed polygon (N, 2) around a point (turns, signed)."""
    v = np.asarray(points_xy, dtype=float) - np.asarray(centre_xy, dtype=float)
    ang = np.arctan2(v[:, 1], v[:, 0])
    d = np.diff(ang, append=ang[:1])
    d = (d + math.pi) % (2 * math.pi) - math.pi
    return float(d.sum() / (2 * math.pi))


_NEAR2 = (2 * B.RING_RADIUS) ** 2


def threaded_on(world, points: np.ndarray) -> str | None:
    """The peg a ring (its centreline points) is threaded on: its loop winds around the peg's axis
    in the board plane and the whole ring lies below the peg's top. None if on no peg."""
    zmax = float(points[:, 2].max())
    cx, cy = (points[:, :2].sum(axis=0) / len(points)).tolist()
    d = world.data
    xpos, site_xpos = d.xpos, d.site_xpos
    for peg in world._peg_list:
        bx, by = xpos[peg.body, :2].tolist()
        if not (cx - bx) ** 2 + (cy - by) ** 2 < _NEAR2:
            continue  # not near this peg: no need for its top or the winding number
        if (
            zmax < float(site_xpos[peg.top_site, 2])
            and abs(winding_number(points[:, :2], (bx, by))) > 0.5
        ):
            return peg.name
    return None


def ring_view(world, ring: str, strain: bool = True) -> tuple[np.ndarray, float | None, str | None]:
    """(centreline points, strain, peg threaded on) of a ring; the strain None unless asked for.
    While the ring and the pegs sleep their state is frozen, so what was derived once at rest is
    reused until they wake."""
    if world.at_rest(ring):
        memo = world.rest_memo.get(ring)
        if memo is None:
            pts = world.ring_points(ring)
            memo = world.rest_memo[ring] = (pts, world.ring_strain(ring), threaded_on(world, pts))
        return memo[0].copy(), memo[1] if strain else None, memo[2]
    world.rest_memo.pop(ring, None)
    pts = world.ring_points(ring)
    return pts, world.ring_strain(ring) if strain else None, threaded_on(world, pts)


def observe(world) -> Observation:
    """Snapshot the world for scoring; clears the world's contact accumulator."""
    touches = world.take_touches()
    arms = world.arm_names
    pegs = world.peg_names
    inst_peg, inst_ground = set(), set()
    ring_peg, ring_board = set(), set()
    for ka, ia, kb, ib in touches:
        if ka == _PEG and kb == _INSTRUMENT:
            inst_peg.add((arms[ib], pegs[ia]))
        elif ka == _BOARD and kb == _INSTRUMENT:
            inst_ground.add(arms[ib])
        elif ka == _PEG and kb == _RING:
            ring_peg.add(ib)
        elif ka == _BOARD and kb == _RING:
            ring_board.add(ib)
    tilts, moved = world.peg_arrays()
    peg_obs = [
        PegObs(name, moved[i], tilts[i], world.pegs[name].broken) for i, name in enumerate(pegs)
    ]
    rings = []
    for i, name in enumerate(world.ring_names):
        _, strain, on = ring_view(world, name)
        rings.append(
            RingObs(
                name=name,
                holders=world.holders(name),
                strain=strain,
                touches_peg=i in ring_peg,
                threaded_on=on,
                touches_board=i in ring_board,
            )
        )
    return Observation(
        time=world.time,
        instrument_peg=frozenset(inst_peg),
        instrument_ground=frozenset(inst_ground),
        rings=tuple(rings),
        pegs=tuple(peg_obs),
    )
