"""Turn the World's state into an :class:`~telescale.observation.Observation` (the bridge between
the physics and the pure scorer).

Contacts are the ones :meth:`World.step` saw since the previous observation (so a flicker between
two observations is not lost). Only an instrument's own geoms count as the instrument touching
something: a held ring that touches a peg is the ring's contact, not the instrument's.

"Threaded" is geometric: the ring's loop, projected on the board plane, winds once around the peg's
axis, and the whole ring lies below the peg's top.
"""

from __future__ import annotations

import math

import numpy as np

from telescale import board as B
from telescale.observation import Observation, PegObs, RingObs
from telescale.world import KIND_BOARD, KIND_INSTRUMENT, KIND_PEG, KIND_RING

__all__ = [
    "Observation",
    "PegObs",
    "RingObs",
    "observe",
    "ring_view",
    "threaded_on",
    "winding_number",
]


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
    for peg in world.pegs.values():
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
        if ka == KIND_PEG and kb == KIND_INSTRUMENT:
            inst_peg.add((arms[ib], pegs[ia]))
        elif ka == KIND_BOARD and kb == KIND_INSTRUMENT:
            inst_ground.add(arms[ib])
        elif ka == KIND_PEG and kb == KIND_RING:
            ring_peg.add(ib)
        elif ka == KIND_BOARD and kb == KIND_RING:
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
