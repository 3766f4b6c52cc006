"""dVRK PSM kinematics (modified DH, Large Needle Driver): forward and analytic inverse.

Frame 0 is the remote centre of motion (RCM). Each joint transform is
``T_i = RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i)`` with the table below, from
jhu-dvrk sawIntuitiveResearchKit ``share/kinematic/PSM.json`` and the LND tool file. The tool tip is
``TIP_OFFSET`` beyond the wrist-yaw axis along frame 6's y (the jaw direction; it continues the
shaft at zero wrist angles), and the tip frame is rotated by dVRK's ``tooltip-offset`` so that its
z axis points along the jaws (approach), as in the ISI convention.

The analytic IK uses the RCM structure: joints 1-3 place the wrist-pitch axis origin (a spherical
coordinate problem about the RCM), joint 4-6 then orient the tip. Out-of-range targets are clamped to
the joint limits and reported in :class:`IKResult.status`; the solver never returns NaN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "DH",
    "JAW_LIMITS",
    "JOINT_LIMITS",
    "JOINT_SPEED_LIMITS",
    "JOINT_NAMES",
    "TIP_OFFSET",
    "IKResult",
    "forward",
    "forward_frames",
    "inverse",
    "inverse_block",
    "inverse_fast",
    "inverse_lists",
    "tip_pose",
]

JOINT_NAMES = ("yaw", "pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")
# alpha, a, d (constant part), theta offset, prismatic?
DH = (
    (math.pi / 2, 0.0, 0.0, math.pi / 2, False),
    (-math.pi / 2, 0.0, 0.0, -math.pi / 2, False),
    (math.pi / 2, 0.0, -0.4318, 0.0, True),
    (0.0, 0.0, 0.4162, 0.0, False),
    (-math.pi / 2, 0.0, 0.0, -math.pi / 2, False),
    (-math.pi / 2, 0.0091, 0.0, -math.pi / 2, False),
)
JOINT_LIMITS = np.array(
    [
        [-1.588, 1.588],
        [-0.925, 0.925],
        [0.0, 0.24],
        [-4.538, 4.538],
        [-1.396, 1.396],
        [-1.396, 1.396],
    ]
)
_LIMITS = tuple((float(lo), float(hi)) for lo, hi in JOINT_LIMITS)
# The servos' joint speed limits [rad/s; m/s for the insertion]: the dVRK PSM's joint velocity
# limits (sawIntuitiveResearchKit, mtsIntuitiveResearchKitPSM: 180 deg/s on the outer yaw and
# pitch, 0.2 m/s on the insertion, three turns a second on the roll and the wrist). The world
# feeds the teleoperation servo targets through them. Without wrist drift a trial's targets move
# well below them (at most 2.1 rad/s, 0.16 m/s and 9.0 rad/s in four trials, docs/design.md);
# they bind when an IK solution jumps (a roll a turn away, a wrist branch flip) and turn the
# jump into a motion the instrument can make.
JOINT_SPEED_LIMITS = np.array([math.pi, math.pi, 0.2, 6 * math.pi, 6 * math.pi, 6 * math.pi])
JAW_LIMITS = (-0.698, 1.396)
TIP_OFFSET = 0.0102
# dVRK tooltip-offset rotation: tip x = -z6, tip y = -x6, tip z = y6.
TOOLTIP_ROTATION = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
WRIST_LINK = 0.0091  # a_6: wrist pitch axis to wrist yaw axis [m]
INSERTION_OFFSET = DH[2][2] + DH[3][2]  # wrist pitch origin sits at q3 + this along the shaft


def _link(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    ca, sa, ct, st = math.cos(alpha), math.sin(alpha), math.cos(theta), math.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def forward_frames(q: np.ndarray) -> list[np.ndarray]:
    """Homogeneous transforms of frames 1..6 and the tip, each in the RCM frame."""
    q = np.asarray(q, dtype=float)
    t = np.eye(4)
    frames = []
    for (alpha, a, d0, off, prismatic), qi in zip(DH, q, strict=True):
        theta = off if prismatic else qi + off
        d = d0 + qi if prismatic else d0
        t = t @ _link(alpha, a, theta, d)
        frames.append(t)
    tip = np.eye(4)
    tip[:3, :3] = t[:3, :3] @ TOOLTIP_ROTATION
    tip[:3, 3] = t[:3, 3] + TIP_OFFSET * t[:3, 1]
    frames.append(tip)
    return frames


def forward(q: np.ndarray) -> np.ndarray:
    """Tool-tip pose (4x4, RCM frame) for joints q (6,) in [rad, rad, m, rad, rad, rad]."""
    return forward_frames(q)[-1]


@dataclass(frozen=True)
class IKResult:
    """Joint solution of :func:`inverse`.

    Attributes:
        q: six joint values within limits.
        status: "ok", or "clamped: <joint names>" when a target was out of reach.
        position_error: distance [m] between the reached and requested tip position.
    """

    q: np.ndarray
    status: str
    position_error: float

    @property
    def ok(self) -> bool:
        """True when the target was reached without clamping."""
        return self.status == "ok"


def _shaft_frame(q1: float, q2: float) -> tuple[float, ...]:
    """R3 (row-major 3x3) of the DH chain for outer yaw q1 and pitch q2 (closed form)."""
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    return (-s1 * s2, -c1, s1 * c2, -c2, 0.0, -s2, c1 * s2, -s1, -c1 * c2)


def tip_pose(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fast closed-form tip position (3,) and rotation (3, 3) in the RCM frame; equals forward()."""
    q1, q2, q3, q4, q5, q6 = (float(v) for v in q)
    r = _shaft_frame(q1, q2)
    s4, c4, s5, c5, s6, c6 = (
        math.sin(q4),
        math.cos(q4),
        math.sin(q5),
        math.cos(q5),
        math.sin(q6),
        math.cos(q6),
    )
    # R5 in frame 3 (closed form), then R6 in frame 5.
    r53 = ((s5 * c4, c4 * c5, -s4), (s4 * s5, s4 * c5, c4), (c5, -s5, 0.0))
    r65 = ((s6, c6, 0.0), (0.0, 0.0, 1.0), (c6, -s6, 0.0))
    r3 = np.array(r).reshape(3, 3)
    r6 = r3 @ np.array(r53) @ np.array(r65)
    shaft = r3[:, 2]
    p = (q3 + INSERTION_OFFSET) * shaft + WRIST_LINK * (r3 @ np.array(r53))[:, 0]
    p = p + TIP_OFFSET * r6[:, 1]
    return p, r6 @ TOOLTIP_ROTATION


def inverse(target: np.ndarray, q_ref: np.ndarray | None = None) -> IKResult:
    """Joints that put the tool tip at ``target`` (4x4 pose in the RCM frame).

    Of the two wrist solutions the one nearest ``q_ref`` (default zeros) within limits is chosen;
    roll and wrist angles are unwrapped toward ``q_ref``.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (4, 4) or not np.isfinite(target).all():
        raise ValueError(f"target={target!r} is invalid: expected a finite 4x4 pose")
    return inverse_fast(target[:3, 3], target[:3, :3], q_ref)


_last_branch: list[tuple[float, int] | None] = [None]
_BRANCHES = ((1.0, 0), (1.0, 1), (-1.0, 0), (-1.0, 1))  # (sign of x5, wrist branch)
# The order to try them in, the last solution's branch first.
_BRANCH_ORDER = {b: (b, *(o for o in _BRANCHES if o != b)) for b in _BRANCHES}


def inverse_fast(
    position: np.ndarray, rotation: np.ndarray, q_ref: np.ndarray | None = None
) -> IKResult:
    """:func:`inverse` for a tip position (3,) and rotation (3, 3), without building a 4x4."""
    ref = None if q_ref is None else tuple(np.asarray(q_ref, dtype=float).tolist())
    return inverse_lists(
        np.asarray(position, dtype=float).tolist(), np.asarray(rotation, dtype=float).tolist(), ref
    )


def inverse_lists(
    position: list[float], rotation: list[list[float]], ref: tuple[float, ...] | None
) -> IKResult:
    """:func:`inverse_fast` on plain Python numbers: position [x, y, z], rotation as three rows,
    the reference joints as a tuple (None: zeros, and every branch is tried)."""
    has_ref = ref is not None
    if ref is None:
        ref = (0.0,) * 6
    # Frame 6 axes from the tip rotation (tip x = -z6, tip y = -x6, tip z = y6).
    rt = rotation
    x6 = [-rt[0][1], -rt[1][1], -rt[2][1]]
    y6 = [rt[0][2], rt[1][2], rt[2][2]]
    z6 = [-rt[0][0], -rt[1][0], -rt[2][0]]
    p0, p1, p2 = position
    px, py, pz = p0 - TIP_OFFSET * y6[0], p1 - TIP_OFFSET * y6[1], p2 - TIP_OFFSET * y6[2]
    # The link a6 joins the wrist-pitch origin p5 to p6 along x5, the common normal of z5 and z6,
    # so x5 _|_ z6. The shaft (through the RCM at the origin, and through p5) lies in the plane
    # spanned by x5 and z6 through p6: x5 is the direction, perpendicular to z6, of the plane
    # through the origin, p6 and z6. Both signs of x5 are candidates.
    dot = px * z6[0] + py * z6[1] + pz * z6[2]
    wx, wy, wz = px - dot * z6[0], py - dot * z6[1], pz - dot * z6[2]
    nw = math.sqrt(wx * wx + wy * wy + wz * wz)
    if nw < 1e-12:  # degenerate: the wrist-yaw axis passes through the RCM
        wx, wy, wz, nw = z6[1], -z6[0], 0.0, math.hypot(z6[0], z6[1]) or 1.0
    wx, wy, wz = wx / nw, wy / nw, wz / nw
    best: tuple[float, list[float]] | None = None
    # Try the branch of the previous solution first (teleoperation moves continuously); only if it
    # leaves the limits or jumps far from the reference are the other three branches solved.
    order = _BRANCH_ORDER.get(_last_branch[0], _BRANCHES)
    for sign, branch in order:
        x5 = (sign * wx, sign * wy, sign * wz)
        p5 = (px - WRIST_LINK * x5[0], py - WRIST_LINK * x5[1], pz - WRIST_LINK * x5[2])
        q = _wrist_solution(p5, x5, x6, ref, branch)
        cost = 0.0
        inside = True
        for qi, ri, (lo, hi) in zip(q, ref, _LIMITS, strict=True):
            d = qi - ri
            cost += d * d
            if qi < lo:
                cost += 1e3 * (lo - qi)
                inside = False
            elif qi > hi:
                cost += 1e3 * (qi - hi)
                inside = False
        if best is None or cost < best[0]:
            best = (cost, q)
            _last_branch[0] = (sign, branch)
        if inside and cost < 0.01 and has_ref:
            break
    assert best is not None
    q = best[1]
    clamped = []
    for i, (lo, hi) in enumerate(_LIMITS):
        if q[i] < lo - 1e-12 or q[i] > hi + 1e-12:
            clamped.append(JOINT_NAMES[i])
            q[i] = min(hi, max(lo, q[i]))
    qa = np.array(q)
    if clamped:
        reached, _ = tip_pose(qa)
        err = float(np.linalg.norm(reached - np.array(position, dtype=float)))
        return IKResult(q=qa, status="clamped: " + ",".join(clamped), position_error=err)
    return IKResult(q=qa, status="ok", position_error=0.0)


def _wrist_solution(
    p5: tuple[float, float, float],
    x5: tuple[float, float, float],
    x6: list[float],
    ref: tuple[float, ...],
    branch: int,
) -> list[float]:
    """The joints of one wrist branch (0: sin q5 >= 0, 1: sin q5 < 0) for a wrist-pitch origin
    p5 and axes x5, x6, with roll and wrist angles unwrapped toward ref."""
    x, y, z = p5
    length = math.sqrt(x * x + y * y + z * z)
    q3 = length - INSERTION_OFFSET
    if length < 1e-12:
        dx, dy, dz = 0.0, 0.0, -1.0
    else:
        dx, dy, dz = x / length, y / length, z / length
    # Shaft direction (third column of R3) is (sin q1 cos q2, -sin q2, -cos q1 cos q2).
    q2 = math.asin(max(-1.0, min(1.0, -dy)))
    q1 = math.atan2(dx, -dz)
    r = _shaft_frame(q1, q2)
    # x5 and x6 in frame 3 (R3^T v).
    a0 = r[0] * x5[0] + r[3] * x5[1] + r[6] * x5[2]
    a1 = r[1] * x5[0] + r[4] * x5[1] + r[7] * x5[2]
    a2 = r[2] * x5[0] + r[5] * x5[1] + r[8] * x5[2]
    b0 = r[0] * x6[0] + r[3] * x6[1] + r[6] * x6[2]
    b1 = r[1] * x6[0] + r[4] * x6[1] + r[7] * x6[2]
    b2 = r[2] * x6[0] + r[5] * x6[1] + r[8] * x6[2]
    # x5 in frame 3 is (sin q5 cos q4, sin q5 sin q4, cos q5): two branches, sin q5 >= 0 or < 0.
    h = math.hypot(a0, a1)
    base4 = math.atan2(a1, a0) if h > 1e-12 else ref[3]
    two_pi = 2 * math.pi
    if branch == 0:
        q4, q5 = base4, math.atan2(h, a2)
    else:
        q4, q5 = base4 + math.pi, math.atan2(-h, a2)
    q4 += two_pi * round((ref[3] - q4) / two_pi)  # unwrap toward the reference
    # The roll range exceeds 2 pi: if the nearest equivalent is past a limit, the one 2 pi away
    # may be inside it.
    if q4 > _LIMITS[3][1] and q4 - two_pi >= _LIMITS[3][0]:
        q4 -= two_pi
    elif q4 < _LIMITS[3][0] and q4 + two_pi <= _LIMITS[3][1]:
        q4 += two_pi
    q5 += two_pi * round((ref[4] - q5) / two_pi)
    s4, c4, s5, c5 = math.sin(q4), math.cos(q4), math.sin(q5), math.cos(q5)
    # x6 in frame 5 = R53^T b, with R53 rows as in tip_pose; x6_5 = (sin q6, 0, cos q6).
    u0 = s5 * c4 * b0 + s4 * s5 * b1 + c5 * b2
    u2 = -s4 * b0 + c4 * b1
    q6 = math.atan2(u0, u2)
    q6 += two_pi * round((ref[5] - q6) / two_pi)
    return [q1, q2, q3, q4, q5, q6]


def _map(f, *cols: np.ndarray) -> np.ndarray:
    """``f`` of Python's math, element by element: the same bits as the scalar solver, where
    NumPy's own vectorised functions may differ in the last place on some CPUs."""
    return np.array(list(map(f, *(c.tolist() for c in cols))), dtype=float)


def _wrap_checked(raw: np.ndarray, ref0: float) -> tuple[np.ndarray, np.ndarray]:
    """``raw`` unwrapped toward the previous row's result (the first row: ref0), as the scalar
    solver does row by row, on the guess that every row takes the first row's number of turns;
    and where that guess holds."""
    two_pi = 2 * math.pi
    turns = float(round((ref0 - raw[0]) / two_pi))
    out = raw + two_pi * turns
    prev = np.concatenate(([ref0], out[:-1]))
    return out, np.rint((prev - raw) / two_pi) == turns


def _speculate(
    position: np.ndarray, rotation: np.ndarray, ref: tuple[float, ...], sign: float, branch: int
) -> tuple[int, np.ndarray]:
    """:func:`inverse_lists` over rows, each row's reference the previous row's solution, on the
    guess that every row takes the first branch tried (``sign``, ``branch``) and needs no roll
    turn past a limit. Returns how many leading rows the guess holds for, and the rows."""
    two_pi = 2 * math.pi
    x6 = -rotation[:, :, 1]
    y6 = rotation[:, :, 2]
    z6 = -rotation[:, :, 0]
    px = position[:, 0] - TIP_OFFSET * y6[:, 0]
    py = position[:, 1] - TIP_OFFSET * y6[:, 1]
    pz = position[:, 2] - TIP_OFFSET * y6[:, 2]
    dot = px * z6[:, 0] + py * z6[:, 1] + pz * z6[:, 2]
    wx, wy, wz = px - dot * z6[:, 0], py - dot * z6[:, 1], pz - dot * z6[:, 2]
    nw = np.sqrt(wx * wx + wy * wy + wz * wz)
    good = nw >= 1e-12
    nw = np.where(good, nw, 1.0)
    wx, wy, wz = wx / nw, wy / nw, wz / nw
    x5x, x5y, x5z = sign * wx, sign * wy, sign * wz
    x, y, z = px - WRIST_LINK * x5x, py - WRIST_LINK * x5y, pz - WRIST_LINK * x5z
    length = np.sqrt(x * x + y * y + z * z)
    good &= length >= 1e-12
    length = np.where(good, length, 1.0)
    q3 = length - INSERTION_OFFSET
    dx, dy, dz = x / length, y / length, z / length
    q2 = _map(math.asin, np.clip(-dy, -1.0, 1.0))
    q1 = _map(math.atan2, dx, -dz)
    s1, c1, s2, c2 = _map(math.sin, q1), _map(math.cos, q1), _map(math.sin, q2), _map(math.cos, q2)
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = (
        -s1 * s2,
        -c1,
        s1 * c2,
        -c2,
        0.0,
        -s2,
        c1 * s2,
        -s1,
        -c1 * c2,
    )
    x60, x61, x62 = x6[:, 0], x6[:, 1], x6[:, 2]
    a0 = r0 * x5x + r3 * x5y + r6 * x5z
    a1 = r1 * x5x + r4 * x5y + r7 * x5z
    a2 = r2 * x5x + r5 * x5y + r8 * x5z
    b0 = r0 * x60 + r3 * x61 + r6 * x62
    b1 = r1 * x60 + r4 * x61 + r7 * x62
    b2 = r2 * x60 + r5 * x61 + r8 * x62
    h = _map(math.hypot, a0, a1)
    good &= h > 1e-12
    base4 = _map(math.atan2, a1, a0)
    if branch == 0:
        q4, q5 = base4, _map(math.atan2, h, a2)
    else:
        q4, q5 = base4 + math.pi, _map(math.atan2, -h, a2)
    q4, ok = _wrap_checked(q4, ref[3])
    good &= ok
    (lo3, hi3) = _LIMITS[3]
    good &= ~(((q4 > hi3) & (q4 - two_pi >= lo3)) | ((q4 < lo3) & (q4 + two_pi <= hi3)))
    q5, ok = _wrap_checked(q5, ref[4])
    good &= ok
    s4, c4, s5, c5 = _map(math.sin, q4), _map(math.cos, q4), _map(math.sin, q5), _map(math.cos, q5)
    u0 = s5 * c4 * b0 + s4 * s5 * b1 + c5 * b2
    u2 = -s4 * b0 + c4 * b1
    q6, ok = _wrap_checked(_map(math.atan2, u0, u2), ref[5])
    good &= ok
    q = np.stack([q1, q2, q3, q4, q5, q6], axis=1)
    diff = q - np.concatenate((np.array([ref]), q[:-1]))
    cost = diff[:, 0] * diff[:, 0]
    for i in range(1, 6):
        cost = cost + diff[:, i] * diff[:, i]
    good &= cost < 0.01
    good &= ((q >= JOINT_LIMITS[:, 0]) & (q <= JOINT_LIMITS[:, 1])).all(axis=1)
    bad = np.flatnonzero(~good)
    return (int(bad[0]) if len(bad) else len(q)), q


_FEW = 16  # rows below which the scalar solver is cheaper than one NumPy pass


def inverse_block(
    position: np.ndarray,
    rotation: np.ndarray,
    ref: tuple[float, ...],
    first_scalar: bool = False,
) -> tuple[np.ndarray, dict[int, IKResult]]:
    """:func:`inverse_lists` for rows of tip positions (n, 3) and rotations (n, 3, 3) in turn,
    each row's reference the previous row's solution (the first row's: ``ref``), with the same
    bits and the same branch memory as calling it row by row.

    The rows are solved with NumPy on the guess that each keeps the last branch and needs no
    other; a row where the guess fails (a branch change, a joint limit, a roll turn, a degenerate
    pose) is solved by :func:`inverse_lists` itself and the guess resumes after it. A few rows,
    and the first row when ``first_scalar`` (the caller knows the branch memory is another
    arm's), are solved by :func:`inverse_lists` at once, which is then cheaper. Returns the
    joints (n, 6) and the result of every row that was not an unclamped first-branch solution."""
    n = len(position)
    out = np.empty((n, 6))
    special: dict[int, IKResult] = {}
    i, scalar_run, misses = 0, 0, 0
    if first_scalar or n < _FEW:
        scalar_run = 1 if n >= _FEW else n
    while i < n:
        if scalar_run == 0:
            sign, branch = _last_branch[0] or _BRANCHES[0]
            held, q = _speculate(position[i:], rotation[i:], ref, sign, branch)
            if held:
                out[i : i + held] = q[:held]
                _last_branch[0] = (sign, branch)
                ref = tuple(q[held - 1].tolist())
                i += held
            # A guess that failed soon twice running is retried only after a run of rows solved
            # one by one (a burst of branch changes or limits), longer the more it failed.
            misses = misses + 1 if held < 16 else 0
            scalar_run = 0 if misses < 2 else 16 << min(misses - 2, 4)
            if i == n:
                break
        res = inverse_lists(position[i].tolist(), rotation[i].tolist(), ref)
        out[i] = res.q
        special[i] = res
        ref = tuple(res.q.tolist())
        i += 1
        scalar_run = max(0, scalar_run - 1)
    return out, special
