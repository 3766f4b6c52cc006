"""Contacts: which kind of thing each geom belongs to, and the pairs seen between observations.

Every geom is classified once (board, peg, ring, instrument, jaw pad, other) with its owner's
index; a contact pair is coded as one integer, so each step records its pairs with one table
lookup, and a step whose pairs equal the last one's is not re-coded. :meth:`ContactLog.take_touches`
hands the pairs seen since the last call to the sensing (a flicker between two observations is not
lost); :meth:`ContactLog.take_seen_touches` does the same for the camera, once per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = [
    "KIND_BOARD",
    "KIND_INSTRUMENT",
    "KIND_OTHER",
    "KIND_PAD",
    "KIND_PEG",
    "KIND_RING",
    "Contact",
    "ContactLog",
]

# Owner categories of each geom, for classifying contacts without Python loops over names.
KIND_OTHER, KIND_BOARD, KIND_PEG, KIND_RING, KIND_INSTRUMENT, KIND_PAD = range(6)


@dataclass(frozen=True)
class Contact:
    """One contact, by name: what touched what, where, and how hard."""

    geom1: str
    geom2: str
    pos: tuple[float, float, float]
    force: float  # normal force [N]


def _decode(codes: set[int]) -> set[tuple[int, int, int, int]]:
    out = set()
    for c in codes:
        a, b = divmod(c, 256)
        out.add((a // 8, a % 8 - 1, b // 8, b % 8 - 1))
    return out


class ContactLog:
    """Mixed into :class:`telescale.world.World`: contact pairs recorded after every step."""

    def _init_touch_codes(self) -> None:
        # Contact pairs seen since the last take_touches(): codes kind_a * 4096 + index_a * 64 +
        # kind_b * 8 + index_b with kind_a < kind_b (pads count as instruments).
        self._touches: set[int] = set()
        self._seen_touches: set[int] = set()  # the same, since the last camera frame
        kind = self.contact_kinds()
        tracked = np.isin(kind, [KIND_BOARD, KIND_PEG, KIND_RING, KIND_INSTRUMENT])
        # One id per geom, kind * 8 + (index + 1), 0 when untracked (tracked kinds are >= 1): the
        # smaller id of a pair is the side with the smaller kind, so min/max order a pair.
        self._touch_id = np.where(tracked, kind * 8 + self.geom_index.astype(np.int64) + 1, 0)
        # The code of every geom pair (see _record_touches), 0 where either geom is not tracked.
        ids = self._touch_id
        lo, hi = np.minimum.outer(ids, ids), np.maximum.outer(ids, ids)
        self._pair_code = np.where(lo > 0, lo * 256 + hi, 0)
        self._codes_of: dict[bytes, frozenset[int]] = {}  # a step's contact list -> its codes

    def contact_kinds(self) -> np.ndarray:
        """Each geom's kind as contacts are classed: jaw pads count as the instrument."""
        kind = self.geom_kind.astype(np.int64)
        kind[kind == KIND_PAD] = KIND_INSTRUMENT
        return kind

    def _record_touches(self) -> None:
        geom = self.data.contact.geom
        key = geom.tobytes()
        if key == self._touch_key:
            return  # the same pairs as the last step: already recorded
        self._touch_key = key
        new = self._codes_of.get(key)
        if new is None:
            # The contact lists of a trial repeat (a held ring against the same pegs and pads):
            # each list's codes are worked out once and looked up after, up to a bound.
            codes = self._pair_code[geom[:, 0], geom[:, 1]]
            new = frozenset(codes[codes > 0].tolist())
            if len(self._codes_of) >= 8192:
                self._codes_of.clear()
            self._codes_of[key] = new
        self._touches |= new
        self._seen_touches |= new

    def take_touches(self) -> set[tuple[int, int, int, int]]:
        """Contact pairs (kind_a, index_a, kind_b, index_b), kind_a <= kind_b, seen since the last
        call; then clear. The scoring's accumulator."""
        out = _decode(self._touches)
        self._touches = set()
        self._touch_key = b""
        return out

    def take_seen_touches(self) -> set[tuple[int, int, int, int]]:
        """:meth:`take_touches` for the camera: its own accumulator, taken once per frame, so that
        what the operator is shown and what the scorer counts never take from each other."""
        out = _decode(self._seen_touches)
        self._seen_touches = set()
        self._touch_key = b""  # a contact that lasts into the next frame is recorded for it too
        return out

    def contact_pairs(self) -> np.ndarray:
        """(ncon, 2) geom ids of the current contacts."""
        d = self.data
        return d.contact.geom[: d.ncon].copy()

    def contacts(self) -> list[Contact]:
        """All current contacts with names and normal forces."""
        m, d = self.model, self.data
        out = []
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            mujoco.mj_contactForce(m, d, i, f6)
            out.append(
                Contact(
                    geom1=m.geom(int(c.geom[0])).name,
                    geom2=m.geom(int(c.geom[1])).name,
                    pos=tuple(float(v) for v in c.pos),
                    force=float(f6[0]),
                )
            )
        return out
