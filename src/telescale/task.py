"""Task geometry of the peg transfer: where each arm grasps a ring, and the order of the transfers.

Pure numpy: used by the synthetic operator's plan and by scripted physics tests alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from telescale import board as B
from telescale.errors import require_choice

__all__ = [
    "DIRECTIONS",
    "GRASP_DEPTH",
    "GRASP_TILT",
    "Transfer",
    "grasp_point",
    "grasp_pose",
    "rotation_quat",
    "tool_quat",
    "transfers",
]

# The two ways the task can run: rings move from the left pegs to the right ones, or back.
DIRECTIONS = ("left-to-right", "right-to-left")
GRASP_DEPTH = 0.0020  # the tube sits this far beyond the tip site, at the jaw tips [m]
GRASP_TILT = math.radians(30.0)  # jaws tilted from vertical along the tube (wrist clear of the peg)


def tool_quat(jaw_dir: np.ndarray, open_dir: np.ndarray) -> np.ndarray:
    """Tip orientation (w, x, y, z) whose jaws point along jaw_dir and open along open_dir."""
    z = np.asarray(jaw_dir, dtype=float)
    z = z / np.linalg.norm(z)
    y = np.asarray(open_dir, dtype=float)
    y = y - (y @ z) * z
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    q = rotation_quat(np.column_stack([x, y, z]))
    return q if q[0] >= 0 else -q


def rotation_quat(r: np.ndarray) -> np.ndarray:
    """The quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, numpy only), with the
    sign and the rounding the method gives: normalise or flip it as the caller needs."""
    tr = np.trace(r)
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0, 0.0, 0.0, 0.0]
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    return np.array(q)


def grasp_point(ring_points: np.ndarray, arm: str) -> tuple[np.ndarray, np.ndarray]:
    """The ring's centreline point an arm grasps (left: its leftmost, right: its rightmost) and the
    unit outward radial direction there (horizontal)."""
    pts = np.asarray(ring_points, dtype=float)
    centre = pts.mean(axis=0)
    # Sample the polygon densely: link midpoints and vertices.
    mids = 0.5 * (pts + np.roll(pts, -1, axis=0))
    cand = np.vstack([pts, mids])
    i = int(np.argmin(cand[:, 0])) if arm == "left" else int(np.argmax(cand[:, 0]))
    p = cand[i]
    radial = p - centre
    radial[2] = 0.0
    n = np.linalg.norm(radial)
    radial = radial / n if n > 1e-9 else np.array([-1.0 if arm == "left" else 1.0, 0.0, 0.0])
    return p, radial


def grasp_pose(
    point: np.ndarray, radial: np.ndarray, tilt: float = GRASP_TILT
) -> tuple[np.ndarray, np.ndarray]:
    """Tip position and orientation that grasp the tube at ``point`` (centreline) from above.

    The jaws open along the horizontal radial direction (across the tube) and lean by ``tilt`` along
    the tube toward +y (away from the operator), which keeps the wrist clear of the peg.
    """
    radial = np.asarray(radial, dtype=float)
    tangent = np.cross([0.0, 0.0, 1.0], radial)
    if tangent[1] < 0:
        tangent = -tangent
    jaw_dir = math.sin(tilt) * tangent - math.cos(tilt) * np.array([0.0, 0.0, 1.0])
    tip = np.asarray(point, dtype=float) - GRASP_DEPTH * jaw_dir
    return tip, tool_quat(jaw_dir, radial)


@dataclass(frozen=True)
class Transfer:
    """One ring's journey: from a source peg, handed from one arm to the other, to a target peg."""

    ring: str
    source: str
    target: str
    giver: str
    taker: str


def transfers(direction: str = "left-to-right") -> tuple[Transfer, Transfer]:
    """The paper's order: the front ring first, then the back ring, in the given direction."""
    require_choice("direction", direction, DIRECTIONS)
    if direction == "left-to-right":
        src, dst, giver, taker = "left", "right", "left", "right"
    else:
        src, dst, giver, taker = "right", "left", "right", "left"
    return (
        Transfer("ring_front", f"peg_front_{src}", f"peg_front_{dst}", giver, taker),
        Transfer("ring_back", f"peg_back_{src}", f"peg_back_{dst}", giver, taker),
    )


def ring_centre_rest(peg: str) -> np.ndarray:
    """Where a ring's centre lies when it rests on the board around a peg."""
    x, y = B.PEG_XY[peg]
    return np.array([x, y, B.RING_TUBE_RADIUS])
