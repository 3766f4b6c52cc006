"""The world's bookkeeping of its arms, pegs and rings: MuJoCo addresses and per-arm state."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from telescale.kinematics import (
    IKResult,
)


@dataclass
class _Arm:
    name: str
    qadr: np.ndarray  # qpos addresses of the six joints
    jaw_qadr: tuple[int, int]
    act: np.ndarray  # actuator ids of the six joints
    jaw_act: tuple[int, int]
    tip_site: int
    wrist_body: int
    pads: tuple[int, int]
    jaw_geoms: tuple[frozenset[int], frozenset[int]]
    rcm_pos: np.ndarray
    rcm_rot: np.ndarray
    grasp_eq: int
    q_ref: np.ndarray = field(default_factory=lambda: np.zeros(6))
    jaw_cmd: float = 0.0
    grasp_ring: int = -1
    grasp_link: int = -1
    need_open: bool = False
    ik_status: str = "ok"
    clamp_count: int = 0
    speed_count: int = 0  # servo targets the joint speed limits held back
    servo_q: np.ndarray | None = None  # the last joint servo targets written or fed
    last_target: tuple[float, ...] | None = None  # position and quaternion of the last IK solve
    last_ik: IKResult | None = None
    q_ref_t: tuple[float, ...] = (0.0,) * 6  # q_ref as floats, for the IK
    rot_key: tuple[float, ...] | None = None  # the quaternion rot_local was computed for
    rot_local: list[list[float]] = field(default_factory=list)  # its rotation in the RCM frame
    branch: tuple[float, int] | None = None  # the IK's branch memory after this arm's last solve


@dataclass
class _Peg:
    name: str
    body: int
    weld: int
    top_site: int
    rest_top: np.ndarray
    broken: bool = False
    break_time: float = math.nan


@dataclass
class _Ring:
    name: str
    bodies: np.ndarray  # link body ids in loop order
    geoms: np.ndarray
    root_qadr: int
    closure: int
    slide_qadr: np.ndarray
