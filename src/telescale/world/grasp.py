"""The grasp assist: an inactive weld per arm, retargeted to the ring link the closing jaws pinch.

When both jaw pads touch a ring link (or one pad touches a link lying between the closing jaws)
and the jaw is commanded closed below ``grasp_close``, the arm's weld is retargeted to the touched
link nearest the tip, holding the pose it had at that instant. It releases when the jaw opens past
``grasp_open``, and slips (lets go) when the force it transmits, less its squeeze along the
opening axis, exceeds ``slip_force``; after a slip the jaw must open before it grasps again. The
ring is never moved by the assist: it is held only by the weld's constraint force.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from telescale import board as B
from telescale.kinematics import TIP_OFFSET
from telescale.mjcf import JAW_END, JAW_GAP, JAW_HALF_WIDTH, JAW_START
from telescale.world.contacts import KIND_RING

if TYPE_CHECKING:
    from telescale.world.parts import _Arm

__all__ = ["JAW_REGION", "GraspAssist", "surely_below"]

JAW_REGION = (JAW_START + 0.002, JAW_END)  # the pads' span along the jaws, from the yaw axis [m]


def surely_below(f: np.ndarray, limit: float) -> bool:
    """True when a force (3,) is surely shorter than ``limit``: its 1-norm, at least its length,
    is below it with room for rounding a billion times over. Every step but the few a weld is
    pulled hard, so the exact length is computed only on those."""
    fx, fy, fz = f.tolist()
    return (abs(fx) + abs(fy) + abs(fz)) * (1 + 1e-9) <= limit


class GraspAssist:
    """Mixed into :class:`telescale.world.World`: grasp, release and slip after every step."""

    def _update_grasp(self, a: _Arm) -> None:
        """After a step: release a grasp whose jaw opened, slip one pulled too hard, or grasp a
        ring link the closing jaws pinch."""
        if a.grasp_ring >= 0:
            if a.jaw_cmd > self.config.grasp_open:
                self._release(a, "release")
            elif self._slips(a):
                self._release(a, "slip")
                a.need_open = True
        elif a.jaw_cmd < self.config.grasp_close and not a.need_open:
            self._try_grasp(a)
        elif a.need_open and a.jaw_cmd > self.config.grasp_open:
            a.need_open = False

    def _pad_touches(self, a: _Arm) -> tuple[set[int], set[int]]:
        """Ring geoms touching each jaw (its pad or its body)."""
        d = self.data
        n = d.ncon
        if n == 0:
            return set(), set()
        geom = d.contact.geom[:n]
        jaw = self._jaw_of_geom[geom]  # 1 or 2 for this arm's jaws (offset by arm), else 0
        ring = self.geom_kind[geom] == KIND_RING
        base = 2 * self.arm_names.index(a.name)
        touched: tuple[set[int], set[int]] = (set(), set())
        for k in (0, 1):
            code = base + k + 1
            for col in (0, 1):
                rows = np.flatnonzero((jaw[:, col] == code) & ring[:, 1 - col])
                if len(rows):
                    touched[k].update(geom[rows, 1 - col].tolist())
        return touched

    def _between_jaws(self, a: _Arm, geom: int) -> bool:
        """The ring link's tube passes between the jaws: within the pads' span along the jaws,
        across the opening no farther than the jaws are apart, and within the jaws' width."""
        d = self.data
        tip = d.site_xpos[a.tip_site]
        rot = d.site_xmat[a.tip_site].reshape(3, 3)
        half = B.RING_CHORD / 2
        centre = d.geom_xpos[geom]
        axis = d.geom_xmat[geom].reshape(3, 3)[:, 2]  # capsule axis
        # Closest point of the link's segment to the tip site.
        u = float(np.clip((tip - centre) @ axis, -half, half))
        p = rot.T @ (centre + u * axis - tip)  # in the tip frame: x width, y opening, z along jaws
        opening = max(self.jaw_angle(a.name), 0.0)
        along = TIP_OFFSET + p[2]
        across = abs(p[1])
        return (
            JAW_REGION[0] <= along <= JAW_REGION[1] + B.RING_TUBE_RADIUS
            and across <= along * math.sin(opening / 2) + JAW_GAP + B.RING_TUBE_RADIUS
            and abs(p[0]) <= JAW_HALF_WIDTH + B.RING_TUBE_RADIUS
        )

    def _try_grasp(self, a: _Arm) -> None:
        t1, t2 = self._pad_touches(a)
        touched = t1 | t2
        if not touched:
            return
        d = self.data
        tip = d.site_xpos[a.tip_site]
        both = {int(self.geom_index[g]) for g in t1} & {int(self.geom_index[g]) for g in t2}
        # Grasp when both pads touch one ring, or one pad touches a ring link lying between the
        # closing jaws (a tube pinched near the tips is held, as by real serrated jaws).
        cands = [g for g in touched if int(self.geom_index[g]) in both or self._between_jaws(a, g)]
        if not cands:
            return
        link_geom = min(cands, key=lambda g: float(np.sum((d.geom_xpos[g] - tip) ** 2)))
        ring = int(self.geom_index[link_geom])
        for other in self._arm_list:  # a second arm may hold the same ring (hand-off)
            if other is not a and other.grasp_ring == ring and other.grasp_link == link_geom:
                return
        body = int(self.model.geom_bodyid[link_geom])
        self._activate_weld(a.grasp_eq, a.wrist_body, body)
        a.grasp_ring = ring
        a.grasp_link = int(link_geom)
        self.events.append((self.time, f"grasp:{a.name}", self._ring_list[ring].name))

    def _activate_weld(self, eq: int, body1: int, body2: int) -> None:
        m, d = self.model, self.data
        m.eq_obj1id[eq] = body1
        m.eq_obj2id[eq] = body2
        # Hold the current relative pose: anchor at body2's origin, relpose = body2 in body1.
        p1, p2 = d.xpos[body1], d.xpos[body2]
        q1, q2 = d.xquat[body1], d.xquat[body2]
        q1inv = np.zeros(4)
        mujoco.mju_negQuat(q1inv, q1)
        rel_p = np.zeros(3)
        mujoco.mju_rotVecQuat(rel_p, p2 - p1, q1inv)
        rel_q = np.zeros(4)
        mujoco.mju_mulQuat(rel_q, q1inv, q2)
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_p
        m.eq_data[eq, 6:10] = rel_q
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1

    def _release(self, a: _Arm, why: str) -> None:
        self.data.eq_active[a.grasp_eq] = 0
        ring = self._ring_list[a.grasp_ring].name
        a.grasp_ring = a.grasp_link = -1
        self.events.append((self.time, f"{why}:{a.name}", ring))

    def _slips(self, a: _Arm) -> bool:
        """Whether the grasp weld's pull exceeds the slip force: the force it transmits, less its
        component along the jaw-opening axis (the pads squeeze the tube along that axis; only
        what pulls the ring out of the jaws, along the jaws or the tube, can make it slip). The
        exact pull is computed only when the force's 1-norm could reach the slip force."""
        i = self._eq_rows(a.grasp_eq)
        if i < 0:
            return False
        f = self.data.efc_force[i : i + 3]
        if surely_below(f, self.config.slip_force):
            return False
        opening = self.data.site_xmat[a.tip_site].reshape(3, 3)[:, 1]
        f = f - (f @ opening) * opening
        return math.sqrt(float(f @ f)) > self.config.slip_force
