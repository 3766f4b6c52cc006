"""Generate the MJCF assets (PSM, peg board, scene) and their meshes from the package's geometry.

The PSM body frames come straight from the DH table in :mod:`telescale.kinematics`, the board and
rings from :mod:`telescale.board`; ``scripts/build_assets.py`` writes them under ``assets/`` and a
test checks that the committed files equal what this module generates.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from telescale import board as B
from telescale.kinematics import (
    DH,
    JAW_LIMITS,
    JOINT_LIMITS,
    JOINT_NAMES,
    TIP_OFFSET,
    TOOLTIP_ROTATION,
)

__all__ = [
    "ARM_PLACEMENT",
    "ArmPlacement",
    "build_all",
    "psm_xml",
    "pegboard_xml",
    "scene_xml",
]

MIN_MUJOCO = "4.0.1"


def _fmt(values, digits: int = 7) -> str:
    out = []
    for v in np.ravel(values):
        v = float(v)
        if abs(v) < 10 ** (-digits):
            v = 0.0
        out.append(f"{v:.{digits}g}")
    return " ".join(out)


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.asarray(r, dtype=float).ravel())
    if q[0] < 0:
        q = -q
    return q


@dataclass(frozen=True)
class ArmPlacement:
    """Where an arm's remote centre of motion sits in the board frame, and where its shaft points.

    Attributes:
        rcm: RCM position [m] in the board frame.
        aim: point [m] the shaft points at with yaw = pitch = 0 (the RCM frame's -z goes there).
    """

    rcm: tuple[float, float, float]
    aim: tuple[float, float, float]

    def rotation(self) -> np.ndarray:
        """RCM frame orientation in the board frame: -z toward ``aim``, x horizontal."""
        z = np.subtract(self.rcm, self.aim)
        z = z / np.linalg.norm(z)
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        return np.column_stack([x, y, z])


# Bimanual da Vinci set-up: ports left and right of the endoscope, instruments angled down and in.
ARM_PLACEMENT = {
    "left": ArmPlacement(rcm=(-0.045, 0.005, 0.115), aim=(0.045, 0.05, 0.0)),
    "right": ArmPlacement(rcm=(0.145, 0.005, 0.115), aim=(0.055, 0.05, 0.0)),
}
ENDOSCOPE_POS = B.ENDOSCOPE_POS
ENDOSCOPE_TARGET = B.ENDOSCOPE_TARGET
STEREO_BASELINE = 0.005  # m between the eyes

# Collision bits: 1 board, 2 instruments, 4 rings, 8 pegs.
BOARD_BITS = (1, 2 | 4 | 8)
INSTRUMENT_BITS = (2, 1 | 4)
SHAFT_BITS = (2, 1)
RING_BITS = (4, 1 | 2 | 8)
PEG_BITS = (8, 1 | 2 | 4)

# Servo gains (kp) per joint; dampratio 1 everywhere. Chosen for a ~300 rad/s bandwidth.
SERVO_KP = {
    "yaw": 300.0,
    "pitch": 300.0,
    "insertion": 9000.0,
    "roll": 1.0,
    "wrist_pitch": 1.0,
    "wrist_yaw": 1.0,
    "jaw": 0.12,
}
ARMATURE = {
    "yaw": 1e-3,
    "pitch": 1e-3,
    "insertion": 0.02,
    "roll": 1e-5,
    "wrist_pitch": 1e-5,
    "wrist_yaw": 1e-5,
    "jaw": 1e-6,
}
FORCE_LIMIT = {
    "yaw": 3.0,
    "pitch": 3.0,
    "insertion": 20.0,
    "roll": 0.05,
    "wrist_pitch": 0.05,
    "wrist_yaw": 0.05,
    "jaw": 0.012,
}

# Instrument dimensions [m].
SHAFT_RADIUS = 0.004  # 8 mm shaft
SHAFT_LENGTH = 0.36
WRIST_RADIUS = 0.0028
JAW_START, JAW_END = 0.0025, 0.0128  # along the jaw direction (frame 6 y), from the yaw axis
JAW_HALF_THICK = 0.0005  # half-thickness of a jaw in the opening direction (1 mm jaws)
JAW_HALF_WIDTH = 0.0009  # half-width along the yaw axis
JAW_GAP = 0.00015  # half-gap between the closed jaws' inner faces


def _link_frame(alpha: float, a: float, d: float, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Body pos and rotation of a modified-DH link relative to its parent (joint at angle 0)."""
    r = _rx(alpha) @ _rz(offset)
    pos = _rx(alpha) @ np.array([a, 0.0, 0.0]) + r @ np.array([0.0, 0.0, d])
    return pos, r


# ---------------------------------------------------------------------------------------------
# Meshes


def _frustum(x0: float, x1: float, y0: float, y1: float, z: float, taper: float):
    """A box-like jaw that narrows toward its tip: vertices, faces (trimesh)."""
    import trimesh

    v = []
    for y, t in ((y0, 1.0), (y1, taper)):
        for x in (x0, x1):
            for zz in (-z * t, z * t):
                v.append((x, y, zz))
    mesh = trimesh.convex.convex_hull(np.array(v))
    return mesh


def build_meshes(directory: str) -> dict[str, str]:
    """Write the instrument meshes (STL) into directory; return {name: filename}."""
    import trimesh

    os.makedirs(directory, exist_ok=True)
    meshes: dict[str, trimesh.Trimesh] = {}
    # Wrist clevis: a short cylinder with two prongs carrying the wrist-pitch pin.
    base = trimesh.creation.cylinder(radius=WRIST_RADIUS, height=0.0055, sections=32)
    base.apply_translation([0, 0, -0.0060])
    prongs = []
    for sx in (-1, 1):
        p = trimesh.creation.box(extents=[0.0016, 0.0044, 0.0055])
        p.apply_translation([sx * 0.0017, 0, -0.0012])
        prongs.append(p)
    pin = trimesh.creation.cylinder(radius=0.0007, height=0.0054, sections=16)
    pin.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0]))
    meshes["wrist_clevis"] = trimesh.util.concatenate([base, *prongs, pin])
    # Yaw link: a rounded block along frame 5's x (the 9.1 mm link), with the yaw pin.
    link = trimesh.creation.capsule(radius=0.0019, height=0.0070, count=[16, 16])
    link.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0]))
    link.apply_translation([0.0045, 0, 0])
    ypin = trimesh.creation.cylinder(radius=0.0008, height=0.0042, sections=16)
    ypin.apply_translation([0.0091, 0, 0])
    meshes["yaw_link"] = trimesh.util.concatenate([link, ypin])
    # Jaws: tapered, with serrations on the inner face (visual only).
    for side, sx in (("jaw_1", 1.0), ("jaw_2", -1.0)):
        x_in = sx * JAW_GAP
        x_out = sx * (JAW_GAP + 2 * JAW_HALF_THICK)
        body = _frustum(
            min(x_in, x_out), max(x_in, x_out), JAW_START - 0.001, JAW_END, JAW_HALF_WIDTH, 0.55
        )
        teeth = []
        for k in range(7):
            y = JAW_START + 0.0012 + k * 0.0013
            t = trimesh.creation.box(extents=[0.00012, 0.0005, 2 * JAW_HALF_WIDTH * 0.8])
            t.apply_translation([x_in - sx * 0.00004, y, 0])
            teeth.append(t)
        meshes[side] = trimesh.util.concatenate([body, *teeth])
    files = {}
    for name, mesh in meshes.items():
        fn = f"{name}.stl"
        mesh.export(os.path.join(directory, fn))
        files[name] = fn
    return files


# ---------------------------------------------------------------------------------------------
# PSM


def psm_xml() -> str:
    """MJCF of one dVRK PSM with a Large Needle Driver, rooted at its RCM body ``rcm``."""
    lim = {n: JOINT_LIMITS[i] for i, n in enumerate(JOINT_NAMES)}
    frames = [_link_frame(alpha, a, d0, off) for alpha, a, d0, off, _ in DH]
    (p1, r1), (p2, r2), (p3, r3), (p4, r4), (p5, r5), (p6, r6) = frames

    def body_attrs(p, r):
        return f'pos="{_fmt(p)}" quat="{_fmt(_quat(r))}"'

    tip_quat = _fmt(_quat(TOOLTIP_ROTATION))
    jaw_lo, jaw_hi = JAW_LIMITS[0] / 2, JAW_LIMITS[1] / 2
    wrist_top = DH[3][2]  # frame 4 sits 0.4162 along the insertion axis from frame 3
    shaft_bottom = wrist_top - 0.0095
    jaw_mid = (JAW_START + JAW_END) / 2
    jaw_half_len = (JAW_END - JAW_START) / 2
    pad_x = JAW_GAP + 0.0001
    pad_lo = JAW_START + 0.002  # the pads run from here to the jaw tip (tip grasps work)

    def jaw(name: str, sx: float, axis: str) -> str:
        cx = sx * (JAW_GAP + JAW_HALF_THICK)
        return f"""
              <body name="{name}">
                <inertial pos="{_fmt([cx, jaw_mid, 0])}" mass="0.0015" diaginertia="3e-8 3e-9 3e-8"/>
                <joint name="{name}" class="jaw" axis="{axis}"/>
                <geom class="visual_metal" type="mesh" mesh="{name}"/>
                <geom name="{name}" class="collision" type="box" pos="{_fmt([cx, jaw_mid, 0])}"
                      size="{_fmt([JAW_HALF_THICK, jaw_half_len, JAW_HALF_WIDTH])}"/>
                <geom name="{name}_pad" class="pad" type="box"
                      pos="{_fmt([sx * pad_x, (pad_lo + JAW_END) / 2, 0])}"
                      size="{_fmt([0.0001, (JAW_END - pad_lo) / 2, JAW_HALF_WIDTH * 0.85])}"/>
              </body>"""

    return f"""<mujoco model="dvrk_psm_lnd">
  <!-- One dVRK PSM carrying a Large Needle Driver, as a serial chain rooted at the remote centre
       of motion (RCM). Generated by scripts/build_assets.py from telescale.kinematics (DH table
       of jhu-dvrk sawIntuitiveResearchKit share/kinematic/PSM.json); do not edit by hand. -->
  <compiler angle="radian" autolimits="true" meshdir="assets"/>

  <default>
    <default class="psm">
      <joint damping="0" armature="1e-5"/>
      <geom contype="{INSTRUMENT_BITS[0]}" conaffinity="{INSTRUMENT_BITS[1]}" friction="0.6 0.01 0.001"
            solref="0.004 1" solimp="0.95 0.99 0.0005"/>
      <position dampratio="1"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="shaft_black"/>
      </default>
      <default class="visual_metal">
        <geom contype="0" conaffinity="0" group="2" density="0" material="steel"/>
      </default>
      <default class="collision">
        <geom group="3" density="0" rgba="0.8 0.3 0.3 0.4"/>
      </default>
      <default class="shaft_collision">
        <geom group="3" density="0" contype="{SHAFT_BITS[0]}" conaffinity="{SHAFT_BITS[1]}"
              rgba="0.8 0.3 0.3 0.4"/>
      </default>
      <default class="pad">
        <geom group="3" density="0" friction="1.5 0.02 0.002" rgba="0.2 0.8 0.2 0.6"/>
      </default>
      <default class="jaw">
        <joint range="{_fmt([jaw_lo, jaw_hi])}" armature="{ARMATURE["jaw"]}" damping="2e-4"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shaft_black" rgba="0.09 0.09 0.1 1" specular="0.6" shininess="0.6"/>
    <material name="steel" rgba="0.72 0.73 0.76 1" specular="0.9" shininess="0.9" reflectance="0.1"/>
    <material name="housing_white" rgba="0.9 0.9 0.88 1" specular="0.3"/>
    <material name="housing_blue" rgba="0.15 0.35 0.7 1" specular="0.3"/>
    <material name="cannula_grey" rgba="0.55 0.57 0.6 0.9" specular="0.5"/>
    <mesh name="wrist_clevis" file="wrist_clevis.stl"/>
    <mesh name="yaw_link" file="yaw_link.stl"/>
    <mesh name="jaw_1" file="jaw_1.stl"/>
    <mesh name="jaw_2" file="jaw_2.stl"/>
  </asset>

  <worldbody>
    <body name="rcm" childclass="psm">
      <site name="rcm" size="0.002" rgba="1 1 0 0.5" group="4"/>
      <body name="yaw_link" {body_attrs(p1, r1)} gravcomp="1">
        <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
        <joint name="yaw" type="hinge" axis="0 0 1" range="{_fmt(lim["yaw"])}" armature="{ARMATURE["yaw"]}"/>
        <body name="pitch_link" {body_attrs(p2, r2)} gravcomp="1">
          <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
          <joint name="pitch" type="hinge" axis="0 0 1" range="{_fmt(lim["pitch"])}" armature="{ARMATURE["pitch"]}"/>
          <!-- cannula through the body wall, centred on the RCM (frame 2: the shaft runs along -y) -->
          <geom name="cannula" class="visual" type="cylinder" material="cannula_grey"
                fromto="0 0.045 0 0 -0.006 0" size="{SHAFT_RADIUS + 0.0012}"/>
          <body name="insertion_link" {body_attrs(p3, r3)} gravcomp="1">
            <inertial pos="0 0 {_fmt(wrist_top - 0.15)}" mass="0.08" diaginertia="1e-3 1e-3 1e-6"/>
            <joint name="insertion" type="slide" axis="0 0 1" range="{_fmt(lim["insertion"])}" armature="{ARMATURE["insertion"]}"/>
            <geom name="shaft" class="visual" type="cylinder" size="{SHAFT_RADIUS}"
                  fromto="0 0 {_fmt(shaft_bottom)} 0 0 {_fmt(shaft_bottom - SHAFT_LENGTH)}"/>
            <geom name="shaft_collision" class="shaft_collision" type="capsule" size="{SHAFT_RADIUS}"
                  fromto="0 0 {_fmt(shaft_bottom)} 0 0 {_fmt(shaft_bottom - 0.16)}"/>
            <!-- instrument housing (the LND's back end) at the top of the shaft -->
            <geom name="housing" class="visual" type="box" material="housing_white"
                  pos="0 0.006 {_fmt(shaft_bottom - SHAFT_LENGTH - 0.02)}" size="0.022 0.03 0.02"/>
            <geom name="housing_badge" class="visual" type="box" material="housing_blue"
                  pos="0 0.0365 {_fmt(shaft_bottom - SHAFT_LENGTH - 0.02)}" size="0.018 0.001 0.012"/>
            <body name="roll_link" {body_attrs(p4, r4)} gravcomp="1">
              <inertial pos="0 0 -0.004" mass="0.004" diaginertia="2e-8 2e-8 1e-8"/>
              <joint name="roll" type="hinge" axis="0 0 1" range="{_fmt(lim["roll"])}" armature="{ARMATURE["roll"]}"/>
              <geom name="wrist_clevis" class="visual_metal" type="mesh" mesh="wrist_clevis"/>
              <geom name="wrist_collision" class="collision" type="capsule" size="{WRIST_RADIUS}"
                    fromto="0 0 -0.0085 0 0 -0.0035"/>
              <body name="wrist_pitch_link" {body_attrs(p5, r5)} gravcomp="1">
                <inertial pos="0.0045 0 0" mass="0.002" diaginertia="5e-9 2e-8 2e-8"/>
                <joint name="wrist_pitch" type="hinge" axis="0 0 1" range="{_fmt(lim["wrist_pitch"])}" armature="{ARMATURE["wrist_pitch"]}"/>
                <geom name="yaw_link" class="visual_metal" type="mesh" mesh="yaw_link"/>
                <geom name="yaw_link_collision" class="collision" type="capsule" size="0.0019"
                      fromto="0.001 0 0 0.008 0 0"/>
                <body name="wrist_yaw_link" {body_attrs(p6, r6)} gravcomp="1">
                  <inertial pos="0 0.002 0" mass="0.001" diaginertia="2e-9 2e-9 2e-9"/>
                  <joint name="wrist_yaw" type="hinge" axis="0 0 1" range="{_fmt(lim["wrist_yaw"])}" armature="{ARMATURE["wrist_yaw"]}"/>
                  <site name="tip" pos="0 {_fmt(TIP_OFFSET)} 0" quat="{tip_quat}" size="0.0006" rgba="1 0 0 0.6" group="4"/>{jaw("jaw_1", 1.0, "0 0 -1")}{jaw("jaw_2", -1.0, "0 0 1")}
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
{_actuators()}
  </actuator>
</mujoco>
"""


def _actuators() -> str:
    lines = []
    for i, name in enumerate(JOINT_NAMES):
        lo, hi = JOINT_LIMITS[i]
        f = FORCE_LIMIT[name]
        lines.append(
            f'    <position name="{name}" class="psm" joint="{name}" kp="{SERVO_KP[name]:g}" '
            f'ctrlrange="{_fmt([lo, hi])}" forcerange="{_fmt([-f, f])}"/>'
        )
    for jaw in ("jaw_1", "jaw_2"):
        f = FORCE_LIMIT["jaw"]
        lines.append(
            f'    <position name="{jaw}" class="psm" joint="{jaw}" kp="{SERVO_KP["jaw"]:g}" '
            f'ctrlrange="{_fmt([JAW_LIMITS[0] / 2, JAW_LIMITS[1] / 2])}" forcerange="{_fmt([-f, f])}"/>'
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Peg board and rings

PEG_MASS = 0.002
PEG_FOOT = (0.0034, 0.0034, 0.0003)  # visual mounting disc (radius, -, half height): no collision
PEG_LIFT = 0.0001  # rest pose hovers this far above the board: no contacts while welded
# Weld softness (direct stiffness, damping) and torque scale: a light push tilts a peg a few
# degrees, a hard one breaks the weld (World.peg_break_force).
PEG_WELD_SOLREF = (0.003, 1.0)
PEG_WELD_SOLIMP = (0.99, 0.995, 0.001)
PEG_WELD_TORQUESCALE = 1.0
# The ring's material sets its continuous stiffnesses; each junction and link then gets the share
# its length implies (springs in series), so the ring bends and stretches alike whatever
# RING_LINKS is. The values are those of the 16-link ring the README's measurements were made on.
_PER_16 = B.RING_LINKS / 16
RING_BALL_STIFFNESS = 2.0e-4 * _PER_16  # N m / rad per junction: E I / chord (bending, twist)
RING_BALL_DAMPING = 2.0e-6 * _PER_16
RING_ARMATURE = 1.0e-9
RING_CLOSURE_SOLREF = (0.002, 1.0)  # stiff: the stretch lives in the links' slide joints
# Stretch: each link slides along its axis against a spring of E A / chord; the circumference's
# stiffness is that over RING_LINKS: 3900 N/m / 16 = 244 N/m (rubber, E ~ 5 MPa, 2 mm section).
RING_SLIDE_STIFFNESS = 3900.0 * _PER_16  # N/m per link
RING_SLIDE_DAMPING = 0.4 * _PER_16  # N s/m
RING_SLIDE_ARMATURE = 0.003  # kg: keeps the stiff slide stable at 1 kHz under implicitfast


def _ring_links(name: str, n: int) -> str:
    """A closed chain of n capsules as two branches from link 0 (half the depth of one chain).

    Link i runs from vertex i to vertex i + 1 along its body x. Branch A holds links 1 .. n/2 - 1
    (forward from link 0's end), branch B links n - 1 down to n/2 (backward from link 0's start);
    the loop closes where the branches meet.
    """
    chord = B.RING_CHORD
    mass = B.RING_MASS / n
    r = B.RING_TUBE_RADIUS
    step = 2 * math.pi / n
    geom = (
        f'<geom name="{{0}}" class="ring" fromto="0 0 0 {_fmt(chord)} 0 0" size="{_fmt(r)}"'
        f' mass="{_fmt(mass)}"/>'
    )
    half = n // 2
    fwd_quat = _fmt(_quat(_rz(step)))
    back_quat = _fmt(_quat(_rz(-step)))
    back_pos = _fmt([-chord * math.cos(-step), -chord * math.sin(-step), 0.0])
    # Branch A: links 1 .. half-1, each at its parent's end, hinged there (its own origin).
    branch_a = ""
    for i in reversed(range(1, half)):
        branch_a = (
            f'<body name="{name}_{i}" pos="{_fmt(chord)} 0 0" quat="{fwd_quat}">'
            f'<joint name="{name}_b{i}" type="ball" class="ring_joint"/>'
            f'<joint name="{name}_s{i}" type="slide" class="ring_slide" axis="1 0 0"/>'
            f"{geom.format(f'{name}_{i}')}{branch_a}</body>"
        )
    # Branch B: links n-1 .. half, each ending at its parent's start, hinged at its own end.
    branch_b = ""
    for i in range(half, n):
        branch_b = (
            f'<body name="{name}_{i}" pos="{back_pos}" quat="{back_quat}">'
            f'<joint name="{name}_b{i}" type="ball" class="ring_joint" pos="{_fmt(chord)} 0 0"/>'
            f'<joint name="{name}_s{i}" type="slide" class="ring_slide" axis="-1 0 0"/>'
            f"{geom.format(f'{name}_{i}')}{branch_b}</body>"
        )
    return (
        f'<body name="{name}_0" pos="0 0 0" quat="1 0 0 0"><freejoint name="{name}_root"/>'
        f"{geom.format(f'{name}_0')}{branch_a}{branch_b}</body>"
    )


def ring_start_pose(peg: str) -> tuple[np.ndarray, np.ndarray]:
    """Position and orientation quaternion of a ring's root link lying on the board around a peg."""
    x, y = B.PEG_XY[peg]
    n = B.RING_LINKS
    v0 = np.array([x + B.RING_RADIUS, y, B.RING_TUBE_RADIUS + 0.0002])
    quat = _quat(_rz(math.pi / 2 + math.pi / n))
    return v0, quat


def pegboard_xml() -> str:
    """MJCF of the peg board: board, four breakable pegs, two o-rings, lights and cameras."""
    pegs = []
    for name, (x, y) in B.PEG_XY.items():
        shaft_top = B.PEG_HEIGHT - B.PEG_RADIUS
        pegs.append(f"""
    <body name="{name}" pos="{_fmt([x, y, PEG_LIFT])}">
      <freejoint name="{name}"/>
      <inertial pos="0 0 {_fmt(B.PEG_HEIGHT / 3)}" mass="{PEG_MASS}" diaginertia="8e-8 8e-8 1e-8"/>
      <geom name="{name}_foot" type="cylinder" size="{_fmt([PEG_FOOT[0], PEG_FOOT[2]])}" pos="0 0 {_fmt(PEG_FOOT[2] - PEG_LIFT)}"
            contype="0" conaffinity="0" group="2" material="peg_plastic" density="0"/>
      <geom name="{name}" class="peg" type="cylinder" size="{_fmt([B.PEG_RADIUS, shaft_top / 2])}"
            pos="0 0 {_fmt(shaft_top / 2)}"/>
      <geom name="{name}_cap" class="peg" type="sphere" size="{_fmt(B.PEG_RADIUS)}" pos="0 0 {_fmt(shaft_top)}"/>
      <site name="{name}_top" pos="0 0 {_fmt(B.PEG_HEIGHT)}" size="0.0008" group="4"/>
    </body>""")
    rings = []
    starts = {"ring_front": "peg_front_left", "ring_back": "peg_back_left"}
    for rname, peg in starts.items():
        pos, quat = ring_start_pose(peg)
        links = _ring_links(rname, B.RING_LINKS)
        links = links.replace(
            f'<body name="{rname}_0" pos="0 0 0" quat="1 0 0 0">',
            f'<body name="{rname}_0" pos="{_fmt(pos)}" quat="{_fmt(quat)}">',
            1,
        )
        rings.append("\n    " + links)
    # The weld point (anchor, in the world frame for a weld to the world) is the peg's base: a far
    # anchor would couple rotation into the translational rows and make the weld soft.
    welds = "\n".join(
        f'    <weld name="{n}_weld" body1="{n}" anchor="{_fmt([x, y, PEG_LIFT])}" '
        f'solref="{_fmt(PEG_WELD_SOLREF)}" solimp="{_fmt(PEG_WELD_SOLIMP)}" '
        f'torquescale="{PEG_WELD_TORQUESCALE:g}"/>'
        for n, (x, y) in B.PEG_XY.items()
    )
    closures = "\n".join(
        f'    <connect name="{r}_closure" body1="{r}_{B.RING_LINKS // 2 - 1}" body2="{r}_{B.RING_LINKS // 2}" '
        f'anchor="{_fmt(B.RING_CHORD)} 0 0" solref="{_fmt(RING_CLOSURE_SOLREF)}" '
        f'solimp="0.99 0.999 0.001"/>'
        for r in B.RING_NAMES
    )
    bx, by, bt = B.BOARD_SIZE
    return f"""<mujoco model="pegboard">
  <!-- Peg board of the peg-transfer task: four breakable pegs at the paper's Fig. 4 positions and
       two rubber o-rings. Generated by scripts/build_assets.py from telescale.board. -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="board">
      <geom contype="{BOARD_BITS[0]}" conaffinity="{BOARD_BITS[1]}" friction="0.8 0.01 0.001"
            solref="0.004 1" solimp="0.95 0.99 0.0005"/>
    </default>
    <default class="peg">
      <geom contype="{PEG_BITS[0]}" conaffinity="{PEG_BITS[1]}" friction="0.5 0.01 0.001"
            solref="0.004 1" solimp="0.95 0.99 0.0005" material="peg_plastic" density="0"/>
    </default>
    <default class="ring">
      <geom type="capsule" contype="{RING_BITS[0]}" conaffinity="{RING_BITS[1]}"
            friction="0.9 0.01 0.001" solref="0.002 1" solimp="0.95 0.99 0.0005" material="rubber"/>
    </default>
    <default class="ring_joint">
      <joint stiffness="{RING_BALL_STIFFNESS:g}" damping="{RING_BALL_DAMPING:g}" armature="{RING_ARMATURE:g}"/>
    </default>
    <default class="ring_slide">
      <joint stiffness="{RING_SLIDE_STIFFNESS:g}" damping="{RING_SLIDE_DAMPING:g}" armature="{RING_SLIDE_ARMATURE:g}"/>
    </default>
  </default>

  <asset>
    <texture name="board_tex" type="2d" builtin="checker" rgb1="0.86 0.84 0.78" rgb2="0.82 0.8 0.74"
             width="256" height="256" mark="edge" markrgb="0.7 0.68 0.62"/>
    <material name="board_mat" texture="board_tex" texrepeat="5 5" specular="0.1"/>
    <texture name="table_tex" type="2d" builtin="flat" rgb1="0.25 0.3 0.35" width="16" height="16"/>
    <material name="table_mat" texture="table_tex" specular="0.05"/>
    <material name="peg_plastic" rgba="0.2 0.55 0.85 1" specular="0.4" shininess="0.5"/>
    <material name="rubber" rgba="0.85 0.2 0.12 1" specular="0.2" shininess="0.2"/>
  </asset>

  <worldbody>
    <geom name="table" class="board" type="plane" size="0.3 0.3 0.01" pos="0.05 0.05 {-bt:g}" material="table_mat"/>
    <geom name="board" class="board" type="box" size="{_fmt([bx / 2, by / 2, bt / 2])}"
          pos="{_fmt([bx / 2, by / 2, -bt / 2])}" material="board_mat"/>{"".join(pegs)}{"".join(rings)}
  </worldbody>

  <equality>
{welds}
{closures}
  </equality>
</mujoco>
"""


def _camera_axes(pos, target) -> str:
    fwd = np.subtract(target, pos)
    fwd = fwd / np.linalg.norm(fwd)
    x = np.cross(fwd, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, fwd)
    return _fmt(np.concatenate([x, y]))


def scene_xml() -> str:
    """MJCF of the full scene: the peg board, both PSMs, the endoscope (mono and stereo) and lights."""
    axes = _camera_axes(ENDOSCOPE_POS, ENDOSCOPE_TARGET)
    xa = np.array([float(v) for v in axes.split()[:3]])
    eye_l = np.array(ENDOSCOPE_POS) - xa * STEREO_BASELINE / 2
    eye_r = np.array(ENDOSCOPE_POS) + xa * STEREO_BASELINE / 2
    arms = []
    for arm, pl in ARM_PLACEMENT.items():
        arms.append(
            f'    <frame name="psm_{arm}_base" pos="{_fmt(pl.rcm)}" quat="{_fmt(_quat(pl.rotation()))}">\n'
            f'      <attach model="psm" body="rcm" prefix="psm_{arm}/"/>\n    </frame>'
        )
    grasps = "\n".join(
        f'    <weld name="psm_{arm}/grasp" body1="psm_{arm}/wrist_yaw_link" body2="ring_front_0" '
        f'active="false" solref="0.002 1" solimp="0.99 0.999 0.001"/>'
        for arm in ARM_PLACEMENT
    )
    return f"""<mujoco model="telescale peg transfer">
  <!-- The peg-transfer scene: two dVRK PSMs over the peg board, seen through a stereo endoscope.
       Generated by scripts/build_assets.py; do not edit by hand. Requires MuJoCo >= {MIN_MUJOCO}. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="pyramidal" impratio="1"
          tolerance="1e-6" iterations="30" ls_iterations="10"/>
  <visual>
    <global offwidth="1920" offheight="1080" fovy="55"/>
    <quality shadowsize="2048" offsamples="4"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0.1 0.1 0.1"/>
    <map znear="0.01" zfar="50"/>
  </visual>
  <size memory="8M"/>

  <include file="pegboard.xml"/>

  <asset>
    <model name="psm" file="../psm_mjcf/psm.xml"/>
  </asset>

  <worldbody>
    <light name="endoscope_light" pos="{_fmt(ENDOSCOPE_POS)}" dir="{_fmt(np.subtract(ENDOSCOPE_TARGET, ENDOSCOPE_POS))}"
           diffuse="0.7 0.7 0.68" specular="0.3 0.3 0.3" castshadow="false" cutoff="70" exponent="2"/>
    <light name="key" pos="0.05 0.05 0.5" dir="0 0 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <camera name="endoscope" pos="{_fmt(ENDOSCOPE_POS)}" xyaxes="{axes}" fovy="55"/>
    <camera name="endoscope_left" pos="{_fmt(eye_l)}" xyaxes="{axes}" fovy="55"/>
    <camera name="endoscope_right" pos="{_fmt(eye_r)}" xyaxes="{axes}" fovy="55"/>
    <camera name="overview" pos="0.05 -0.22 0.22" xyaxes="1 0 0 0 0.7 0.7" fovy="45"/>
{chr(10).join(arms)}
  </worldbody>

  <equality>
{grasps}
  </equality>
</mujoco>
"""


def build_all(root: str) -> list[str]:
    """Write every generated asset under ``root`` (the repository's assets/); return the paths."""
    psm_dir = os.path.join(root, "psm_mjcf")
    board_dir = os.path.join(root, "pegboard")
    os.makedirs(psm_dir, exist_ok=True)
    os.makedirs(board_dir, exist_ok=True)
    written = []
    files = build_meshes(os.path.join(psm_dir, "assets"))
    written += [os.path.join(psm_dir, "assets", f) for f in files.values()]
    for path, text in (
        (os.path.join(psm_dir, "psm.xml"), psm_xml()),
        (os.path.join(board_dir, "pegboard.xml"), pegboard_xml()),
        (os.path.join(board_dir, "scene.xml"), scene_xml()),
    ):
        with open(path, "w") as f:
            f.write(text)
        written.append(path)
    return written
