"""The scene's facts, one source each: board and ring geometry, names, the arms' home poses and
workspace boxes, the endoscope. Shared by the MJCF assets, the world, the scaling policies, the
safety filter, the operator and the task plan.

World frame = board frame: origin at the board's front-left corner on its top surface, z up, x to
the operator's right, y away from the operator. Sizes in metres.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ARMS",
    "BOARD_SIZE",
    "ENDOSCOPE_POS",
    "ENDOSCOPE_TARGET",
    "ENDOSCOPE_VIEW",
    "HOME",
    "PEG_HEIGHT",
    "PEG_NAMES",
    "PEG_RADIUS",
    "PEG_XY",
    "RING_NAMES",
    "RING_RADIUS",
    "RING_TUBE_RADIUS",
    "RING_CHORD",
    "RING_LINKS",
    "RING_MASS",
    "WORKSPACE",
    "peg_tops",
]

ARMS = ("left", "right")
BOARD_SIZE = (0.100, 0.100, 0.006)  # x, y, thickness
# Peg centres as in the paper's Fig. 4 (mm): (30, 40), (30, 60), (70, 40), (70, 60); front = y 40.
PEG_XY = {
    "peg_front_left": (0.030, 0.040),
    "peg_back_left": (0.030, 0.060),
    "peg_front_right": (0.070, 0.040),
    "peg_back_right": (0.070, 0.060),
}
PEG_NAMES = tuple(PEG_XY)
PEG_RADIUS = 0.0025  # 5 mm diameter posts
PEG_HEIGHT = 0.020  # above the board top
# Rubber o-rings: centreline radius 6.5 mm, cross-section 2 mm (inner diameter 11 mm on a 5 mm peg:
# 3 mm radial clearance), as a closed chain of RING_LINKS rigid capsules.
RING_NAMES = ("ring_front", "ring_back")
RING_RADIUS = 0.0065
RING_TUBE_RADIUS = 0.001
RING_LINKS = 16
RING_MASS = 0.0002  # kg
RING_CHORD = 2 * RING_RADIUS * float(np.sin(np.pi / RING_LINKS))


# Tool-tip start positions [m] per arm: above the board, clear of the pegs.
HOME = {"left": (0.022, 0.028, 0.045), "right": (0.078, 0.028, 0.045)}
# The slave's workspace box per arm (lower, upper corner) [m]: the board with a margin, the tip at
# most 3 mm into the board (telescale.safety).
WORKSPACE = {
    "left": ((-0.030, -0.030, -0.003), (0.110, 0.130, 0.100)),
    "right": ((-0.010, -0.030, -0.003), (0.130, 0.130, 0.100)),
}
# The endoscope: where it is, what it looks at, and its view direction (TARGET - POS, written out
# exactly so that nothing downstream depends on the rounding of a subtraction; a test holds the
# three together).
ENDOSCOPE_POS = (0.05, -0.006, 0.085)
ENDOSCOPE_TARGET = (0.05, 0.056, 0.0)
ENDOSCOPE_VIEW = (0.0, 0.062, -0.085)


def peg_tops() -> np.ndarray:
    """Peg-top centres (4, 3) [m] at rest, in PEG_NAMES order."""
    return np.array([[x, y, PEG_HEIGHT] for x, y in PEG_XY.values()])
