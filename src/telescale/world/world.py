"""The MuJoCo world: two dVRK PSMs over the peg board, with a grasp assist and breakable pegs.

Everything MuJoCo-specific lives here (and in :mod:`telescale.sensing` and :mod:`telescale.render`).
Arms are commanded with a tool-tip pose target in the board frame and a jaw angle; the analytic IK
of :mod:`telescale.kinematics` turns the pose into joint targets for the position servos.

Grasp assist: an inactive weld per arm is retargeted, when both jaw pads touch a ring link and the
jaw is commanded closed below ``grasp_close``, to the touched link nearest the tip, holding the pose
it had at that instant. It releases when the jaw opens past ``grasp_open``, and slips (lets go) when
the force it transmits exceeds ``slip_force``; after a slip the jaw must open before it grasps again.
The rings are closed chains of rigid capsules on stiff ball joints, so welding one link holds the
ring's twist the way clamped jaws do; a 1D flex cannot (its bending model is twist-free, so a ring
held at one point rolls about its tangent and hangs vertically).

Breakable pegs: each peg is a free body held by a weld to the board; when the weld's force exceeds
``peg_break_force`` the weld is switched off for good and the peg is free to fall.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from telescale import board as B
from telescale import kinematics
from telescale.errors import ConfigError, SimulationError, require_choice
from telescale.kinematics import (
    JAW_LIMITS,
    JOINT_SPEED_LIMITS,
    IKResult,
    inverse_block,
    inverse_lists,
    tip_pose,
)
from telescale.task import DIRECTIONS, tool_quat
from telescale.world.config import WorldConfig, scene_path
from telescale.world.contacts import (
    KIND_BOARD,
    KIND_INSTRUMENT,
    KIND_OTHER,
    KIND_PAD,
    KIND_PEG,
    KIND_RING,
    ContactLog,
)
from telescale.world.grasp import GraspAssist, surely_below
from telescale.world.parts import _Arm, _Peg, _Ring

# set_tip_target keeps the previous joint targets when the pose target moved less than this (m,
# and quaternion components, i.e. ~10 urad): 5 um, far below the servos' tracking error; it saves
# most IK solves while a hand only trembles.
IK_SKIP = 5e-6
_HEALTH_WARNINGS = {
    int(mujoco.mjtWarning.mjWARN_BADQACC): "bad acceleration",
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "bad position",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "bad velocity",
    int(mujoco.mjtWarning.mjWARN_CONTACTFULL): "contact buffer full",
    int(mujoco.mjtWarning.mjWARN_CNSTRFULL): "constraint buffer full",
}
_W_QACC, _W_QPOS, _W_QVEL, _W_CON, _W_EFC = (int(k) for k in _HEALTH_WARNINGS)
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


class World(ContactLog, GraspAssist):
    """Loads the scene, steps MuJoCo and exposes the task's state by name. Contact bookkeeping
    (:mod:`telescale.world.contacts`) and the grasp assist (:mod:`telescale.world.grasp`) are
    mixed in."""

    def __init__(self, config: WorldConfig | None = None, scene: str | Path | None = None) -> None:
        self.config = config or WorldConfig()
        path = Path(scene) if scene is not None else scene_path()
        if not path.exists():
            raise ConfigError(f"scene={str(path)!r} does not exist: expected an MJCF file")
        self.model = mujoco.MjModel.from_xml_path(str(path))
        self.model.opt.timestep = self.config.timestep
        self._servo_step = JOINT_SPEED_LIMITS * self.config.timestep  # per physics step
        if self.config.sleep:
            self.model.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.arm_names = B.ARMS
        self.peg_names = B.PEG_NAMES
        self.ring_names = B.RING_NAMES
        self.geom_kind = np.full(m.ngeom, KIND_OTHER, dtype=np.int8)
        self.geom_index = np.full(m.ngeom, -1, dtype=np.int16)  # arm / peg / ring index
        self.arms = {name: self._bind_arm(i, name) for i, name in enumerate(self.arm_names)}
        self.pegs = {name: self._bind_peg(i, name) for i, name in enumerate(self.peg_names)}
        self.rings = {name: self._bind_ring(i, name) for i, name in enumerate(self.ring_names)}
        for gname in ("board", "table"):
            self.geom_kind[m.geom(gname).id] = KIND_BOARD
        self._arm_list = list(self.arms.values())
        # Which arm's jaw each geom belongs to: 2 * arm index + jaw (1 or 2), 0 for other geoms.
        self._jaw_of_geom = np.zeros(m.ngeom, dtype=np.int8)
        for i, arm in enumerate(self._arm_list):
            for k, geoms in enumerate(arm.jaw_geoms):
                self._jaw_of_geom[list(geoms)] = 2 * i + k + 1
        self._peg_list = list(self.pegs.values())
        self._peg_bodies = np.array([p.body for p in self._peg_list])
        self._ring_list = list(self.rings.values())
        self._ring_of_body = np.full(m.nbody, -1, dtype=np.int16)
        for i, r in enumerate(self._ring_list):
            self._ring_of_body[r.bodies] = i
        self.events: list[tuple[float, str, str]] = []
        self.direction = "left-to-right"
        self._init_touch_codes()
        self.reset()

    # -- binding names to ids -------------------------------------------------------------------

    def _bind_arm(self, index: int, arm: str) -> _Arm:
        m = self.model
        p = f"psm_{arm}/"
        joints = ("yaw", "pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")
        qadr = np.array([m.jnt_qposadr[m.joint(p + j).id] for j in joints])
        act = np.array([m.actuator(p + j).id for j in joints])
        rcm_body = m.body(p + "rcm").id
        wrist = m.body(p + "wrist_yaw_link").id
        for g in range(m.ngeom):
            if m.geom_contype[g] and self._in_subtree(m.geom_bodyid[g], rcm_body):
                self.geom_kind[g] = KIND_INSTRUMENT
                self.geom_index[g] = index
        pads = (m.geom(p + "jaw_1_pad").id, m.geom(p + "jaw_2_pad").id)
        for g in pads:
            self.geom_kind[g] = KIND_PAD
        jaw_geoms = tuple(
            frozenset(
                g
                for g in range(m.ngeom)
                if m.geom_bodyid[g] == m.body(p + j).id and m.geom_contype[g]
            )
            for j in ("jaw_1", "jaw_2")
        )
        return _Arm(
            name=arm,
            qadr=qadr,
            jaw_qadr=(
                int(m.jnt_qposadr[m.joint(p + "jaw_1").id]),
                int(m.jnt_qposadr[m.joint(p + "jaw_2").id]),
            ),
            act=act,
            jaw_act=(m.actuator(p + "jaw_1").id, m.actuator(p + "jaw_2").id),
            tip_site=m.site(p + "tip").id,
            wrist_body=wrist,
            pads=pads,
            jaw_geoms=jaw_geoms,
            rcm_pos=np.zeros(3),
            rcm_rot=np.eye(3),
            grasp_eq=m.equality(p + "grasp").id,
        )

    def _in_subtree(self, body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = self.model.body_parentid[body]
        return False

    def _bind_peg(self, index: int, peg: str) -> _Peg:
        m = self.model
        for g in (m.geom(peg).id, m.geom(peg + "_cap").id):
            self.geom_kind[g] = KIND_PEG
            self.geom_index[g] = index
        return _Peg(
            name=peg,
            body=m.body(peg).id,
            weld=m.equality(peg + "_weld").id,
            top_site=m.site(peg + "_top").id,
            rest_top=np.zeros(3),
        )

    def _bind_ring(self, index: int, ring: str) -> _Ring:
        m = self.model
        bodies = np.array([m.body(f"{ring}_{i}").id for i in range(B.RING_LINKS)])
        geoms = np.array([m.geom(f"{ring}_{i}").id for i in range(B.RING_LINKS)])
        self.geom_kind[geoms] = KIND_RING
        self.geom_index[geoms] = index
        return _Ring(
            name=ring,
            bodies=bodies,
            geoms=geoms,
            root_qadr=int(m.jnt_qposadr[m.joint(ring + "_root").id]),
            closure=m.equality(ring + "_closure").id,
            slide_qadr=np.array(
                [m.jnt_qposadr[m.joint(f"{ring}_s{i}").id] for i in range(1, B.RING_LINKS)]
            ),
        )

    # -- lifecycle ------------------------------------------------------------------------------

    def reset(self, direction: str = "left-to-right") -> None:
        """Reset physics to the start of a trial; rings start on the ``direction``'s source pegs."""
        require_choice("direction", direction, DIRECTIONS)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.direction = direction
        side = "left" if direction == "left-to-right" else "right"
        for ring, row in (("ring_front", "front"), ("ring_back", "back")):
            x, y = B.PEG_XY[f"peg_{row}_{side}"]
            self.set_ring_pose(ring, np.array([x, y, B.RING_TUBE_RADIUS + 0.0002]))
        for peg in self._peg_list:
            peg.broken = False
            peg.break_time = math.nan
            d.eq_active[peg.weld] = 1
        for arm in self._arm_list:
            d.eq_active[arm.grasp_eq] = 0
            arm.grasp_ring = arm.grasp_link = -1
            arm.need_open = False
            arm.clamp_count = 0
            arm.speed_count = 0
            arm.ik_status = "ok"
            arm.last_target = arm.last_ik = None
            arm.jaw_cmd = math.nan  # mj_resetData zeroed the actuators: set_jaw must write them
        self.events = []
        self._touches = set()
        self._seen_touches = set()
        self._touch_key = b""  # the geom pairs of the last recorded step
        self.rest_memo: dict[str, tuple] = {}  # per ring, what sensing derived while at rest
        self._pegs_memo: tuple | None = None  # the pegs as read while they all sleep
        self._warn = d.warning.number  # a view: MuJoCo's warning counters
        self._ctrl = d.ctrl  # a view: MjData's buffers stay where they are
        self.block_ran = 0  # steps a failed drive_block took
        self._eq_start: list[int] | None = None  # this step's equality row ids
        mujoco.mj_kinematics(m, d)
        for arm in self._arm_list:
            base = m.body(f"psm_{arm.name}/rcm").id
            arm.rcm_pos = d.xpos[base].copy()
            arm.rcm_rot = d.xmat[base].reshape(3, 3).copy()
            arm.rot_key = None
            arm.branch = None
        for arm, pos in zip(self._arm_list, self.home_positions(), strict=True):
            arm.q_ref = np.zeros(6)
            arm.q_ref_t = (0.0,) * 6
            self.set_tip_target(arm.name, pos, self.down_quat())
            d.qpos[arm.qadr] = d.ctrl[arm.act]
            self.set_jaw(arm.name, 0.6)
            d.qpos[list(arm.jaw_qadr)] = 0.3
        mujoco.mj_forward(m, d)
        for peg in self._peg_list:
            peg.rest_top = d.site_xpos[peg.top_site].copy()

    def set_ring_pose(self, ring: str, centre: np.ndarray, yaw: float = 0.0) -> None:
        """Put a ring, at rest and unstretched, with its centre at ``centre`` [m] (set-up only)."""
        r = self.rings[ring]
        m, d = self.model, self.data
        n = B.RING_LINKS
        c, s = math.cos(yaw), math.sin(yaw)
        v0 = np.asarray(centre, dtype=float) + B.RING_RADIUS * np.array([c, s, 0.0])
        heading = yaw + math.pi / 2 + math.pi / n  # link 0 runs from vertex 0 toward vertex 1
        a = r.root_qadr
        d.qpos[a : a + 3] = v0
        d.qpos[a + 3 : a + 7] = [math.cos(heading / 2), 0.0, 0.0, math.sin(heading / 2)]
        dof = m.jnt_dofadr[m.joint(ring + "_root").id]
        d.qvel[dof : dof + 6] = 0.0
        for b in r.bodies[1:]:
            for j in range(m.body_jntnum[b]):
                jid = m.body_jntadr[b] + j
                qa = m.jnt_qposadr[jid]
                if m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_BALL:
                    d.qpos[qa : qa + 4] = _IDENTITY
                else:
                    d.qpos[qa] = 0.0
                va = m.jnt_dofadr[jid]
                nd = 3 if m.jnt_type[jid] == mujoco.mjtJoint.mjJNT_BALL else 1
                d.qvel[va : va + nd] = 0.0
        mujoco.mj_forward(m, d)

    @staticmethod
    def home_positions() -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip start positions [m] of the left and right arms (above the board, clear of pegs)."""
        return np.array(B.HOME["left"]), np.array(B.HOME["right"])

    @staticmethod
    def down_quat(yaw: float = 0.0) -> np.ndarray:
        """Tip orientation pointing straight down with the jaws opening along board y, turned by yaw."""
        return tool_quat([0.0, 0.0, -1.0], [-math.sin(yaw), math.cos(yaw), 0.0])

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    # -- commands -------------------------------------------------------------------------------

    def set_tip_target(self, arm: str, position: np.ndarray, quat: np.ndarray) -> IKResult:
        """Drive an arm's tool tip toward a pose in the board frame (position [m], quat w x y z)."""
        a = self.arms[arm]
        px, py, pz = np.asarray(position, dtype=float).tolist()
        qw, qx, qy, qz = np.asarray(quat, dtype=float).tolist()
        res = self._solve(a, px, py, pz, qw, qx, qy, qz)
        self.data.ctrl[a.act] = res.q
        a.servo_q = res.q.copy()
        return res

    def joint_targets(self, arm: str, positions: np.ndarray, quats: np.ndarray) -> np.ndarray:
        """The joint servo targets (n, 6) that :meth:`set_tip_target` would set for each pose in
        turn (positions (n, 3), quats (n, 4)), without writing them: the trial loop computes a
        camera frame's worth of targets at once and feeds them to the servos tick by tick.

        The targets are one physics step apart and move no faster than the servos' joint speed
        limits (:data:`~telescale.kinematics.JOINT_SPEED_LIMITS`): a jump of the IK solution (a
        roll a turn away past its limit, a wrist branch flip) becomes a motion at those speeds
        instead of a step the servos would whip the instrument through."""
        a = self.arms[arm]
        out = self._solve_block(a, np.asarray(positions, dtype=float), np.asarray(quats, float))
        prev = a.servo_q
        if prev is not None:
            step = self._servo_step
            if (np.abs(np.diff(out, axis=0, prepend=prev[None])) > step).any():
                q = prev
                for k in range(len(out)):
                    want = out[k] - q
                    moved = np.clip(want, -step, step)
                    if (moved != want).any():
                        a.speed_count += 1
                    q = out[k] = q + moved
        a.servo_q = out[-1].copy()
        return out

    def _solve_block(self, a: _Arm, positions: np.ndarray, quats: np.ndarray) -> np.ndarray:
        """:meth:`_solve` for each pose in turn, with the same bits and the same state after: the
        poses that moved IK_SKIP or more from the last solved one are found in one pass, their
        rotations and RCM-frame positions are computed together (the same per-pose NumPy
        products, stacked), and :func:`~telescale.kinematics.inverse_block` solves them."""
        rows = positions.tolist()
        qrows = quats.tolist()
        n = len(rows)
        solved: list[int] = []
        have = a.last_ik is not None
        before = a.last_ik.q if have else None
        if have:
            lx, ly, lz, lw, l1, l2, l3 = a.last_target
        for k in range(n):
            px, py, pz = rows[k]
            qw, qx, qy, qz = qrows[k]
            if (
                have
                and abs(px - lx) < IK_SKIP
                and abs(py - ly) < IK_SKIP
                and abs(pz - lz) < IK_SKIP
                and abs(qw - lw) < IK_SKIP
                and abs(qx - l1) < IK_SKIP
                and abs(qy - l2) < IK_SKIP
                and abs(qz - l3) < IK_SKIP
            ):
                continue  # the target moved less than IK_SKIP: the servo targets stand
            lx, ly, lz, lw, l1, l2, l3 = px, py, pz, qw, qx, qy, qz
            have = True
            solved.append(k)
        if not solved:
            return np.tile(a.last_ik.q, (n, 1))
        idx = np.array(solved)
        quat = quats[idx]
        # A rotation is computed where the quaternion differs from the last solve's.
        prev = np.empty_like(quat)
        prev[1:] = quat[:-1]
        if a.rot_key is None:
            changed = np.ones(len(idx), dtype=bool)
        else:
            prev[0] = a.rot_key
            changed = (quat != prev).any(axis=1)
        rot_t = a.rcm_rot.T
        new = quat[changed]
        new = new / np.sqrt(np.matmul(new[:, None, :], new[:, :, None])[:, 0, :])
        mats = np.empty((len(new), 9))
        for i in range(len(new)):
            mujoco.mju_quat2Mat(mats[i], new[i])
        local_new = np.matmul(rot_t[None], mats.reshape(-1, 3, 3))
        # Each solve's rotation: the last one computed at or before it.
        which = np.cumsum(changed) - 1
        if changed[0]:
            rot_local = local_new[which]
        else:
            rot_local = np.concatenate((np.array([a.rot_local]), local_new))[which + 1]
        p_local = np.matmul(rot_t[None], (positions[idx] - a.rcm_pos)[:, :, None])[:, :, 0]
        # The branch memory is shared by the arms: if the other arm moved it, the first solve
        # tries that arm's branch first and changes it back.
        first_scalar = a.branch is not None and a.branch != kinematics._last_branch[0]
        q, special = inverse_block(p_local, rot_local, a.q_ref_t, first_scalar)
        a.branch = kinematics._last_branch[0]
        last = len(idx) - 1
        res = special.get(last) or IKResult(q=q[last].copy(), status="ok", position_error=0.0)
        a.clamp_count += sum(not r.ok for r in special.values())
        a.last_target = (*rows[solved[-1]], *qrows[solved[-1]])
        a.last_ik = res
        a.q_ref = res.q
        a.q_ref_t = tuple(res.q.tolist())
        a.ik_status = res.status
        a.rot_key = tuple(qrows[solved[-1]])
        a.rot_local = rot_local[last].tolist()
        # Every pose takes the last solve at or before it; poses before the first solve keep
        # the previous block's.
        at = np.searchsorted(idx, np.arange(n), side="right") - 1
        if at[0] >= 0:
            return q[at]
        return np.concatenate((before[None], q))[at + 1]

    def _solve(
        self, a: _Arm, px: float, py: float, pz: float, qw: float, qx: float, qy: float, qz: float
    ) -> IKResult:
        """IK for a tip pose, or the last solution if the target moved less than IK_SKIP."""
        last = a.last_target
        if (
            a.last_ik is not None
            and abs(px - last[0]) < IK_SKIP
            and abs(py - last[1]) < IK_SKIP
            and abs(pz - last[2]) < IK_SKIP
            and abs(qw - last[3]) < IK_SKIP
            and abs(qx - last[4]) < IK_SKIP
            and abs(qy - last[5]) < IK_SKIP
            and abs(qz - last[6]) < IK_SKIP
        ):
            return a.last_ik  # the target moved less than IK_SKIP: the servo targets stand
        # Target position and rotation in the RCM frame (R_rcm^T); the rotation is kept for the
        # next solve, as orientation changes far less often than position.
        quat = (qw, qx, qy, qz)
        if a.rot_key != quat:
            q = np.array(quat)
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, q / math.sqrt(float(q @ q)))
            a.rot_key = quat
            a.rot_local = (a.rcm_rot.T @ rot.reshape(3, 3)).tolist()
        p_local = (a.rcm_rot.T @ (np.array([px, py, pz]) - a.rcm_pos)).tolist()
        res = inverse_lists(p_local, a.rot_local, a.q_ref_t)
        a.last_target = (px, py, pz, qw, qx, qy, qz)
        a.last_ik = res
        a.q_ref = res.q
        a.q_ref_t = tuple(res.q.tolist())
        a.ik_status = res.status
        if not res.ok:
            a.clamp_count += 1
        return res

    def jaw_ctrl(self, angles: np.ndarray) -> np.ndarray:
        """The jaw commands :meth:`set_jaw` would hold for each angle: clamped to the jaw limits."""
        return np.clip(angles, JAW_LIMITS[0], JAW_LIMITS[1])

    def set_jaw(self, arm: str, angle: float) -> None:
        """Command the jaw opening angle [rad] (negative squeezes); clamped to the jaw limits."""
        a = self.arms[arm]
        angle = min(JAW_LIMITS[1], max(JAW_LIMITS[0], float(angle)))
        if angle == a.jaw_cmd:
            return  # the actuators already hold this command
        a.jaw_cmd = angle
        self.data.ctrl[a.jaw_act[0]] = angle / 2
        self.data.ctrl[a.jaw_act[1]] = angle / 2

    # -- stepping -------------------------------------------------------------------------------

    def drive(self, ctrl: np.ndarray, jaws: tuple[float, ...]) -> None:
        """One step with every actuator's command ``ctrl`` (nu,) and the arms' jaw commands
        (as :meth:`set_jaw` leaves them, in ``arm_names`` order, for the grasp assist)."""
        self.drive_block(np.asarray(ctrl)[None], [tuple(jaws)], 0, 1)

    def drive_block(
        self, ctrl_rows: np.ndarray, jaws: list[tuple[float, ...]], start: int, stop: int
    ) -> None:
        """:meth:`drive` with ``ctrl_rows[k]`` and ``jaws[k]`` for k from start to stop - 1. If a
        step fails, ``block_ran`` is the number of steps taken, the failed one included."""
        ctrl = self._ctrl
        arms = self._arm_list
        step = self._step_once
        held = None
        k = start
        try:
            for k in range(start, stop):
                ctrl[:] = ctrl_rows[k]
                j = jaws[k]
                if j != held:  # nothing else sets jaw_cmd: unchanged commands need no writing
                    for a, v in zip(arms, j, strict=True):
                        a.jaw_cmd = v
                    held = j
                step()
        except SimulationError:
            self.block_ran = k - start + 1
            raise

    def step(self, n: int = 1) -> None:
        """Advance the physics n steps, running the grasp assist and the peg welds after each."""
        for _ in range(n):
            self._step_once()

    def _step_once(self) -> None:
        d = self.data
        t = d.time
        mujoco.mj_step(self.model, d)
        # MuJoCo checks qpos, qvel and qacc for NaN and runaway values itself (and resets the
        # state when it finds them); its warning counters are the whole health check.
        warn = self._warn
        if warn[_W_QACC] or warn[_W_QPOS] or warn[_W_QVEL] or warn[_W_CON] or warn[_W_EFC]:
            self._raise_health(t)
        self._eq_start = None  # the equality rows moved: find them again when asked
        if d.ncon:
            self._record_touches()
        close = self.config.grasp_close
        for a in self._arm_list:
            # An arm with its jaw open, holding nothing, has nothing to check.
            if a.grasp_ring >= 0 or a.need_open or a.jaw_cmd < close:
                self._update_grasp(a)
        if d.ne:
            self._update_pegs()

    def _raise_health(self, t: float | None = None) -> None:
        """Stop the physics with the reason: a MuJoCo warning that means the state is not to be
        trusted (bad acceleration, position or velocity; contact or constraint buffer full) or a
        non-finite state. ``t`` is the time of the step that failed (MuJoCo resets the clock)."""
        d = self.data
        when = d.time if t is None else t
        for k, what in _HEALTH_WARNINGS.items():
            if int(d.warning[k].number):
                raise SimulationError(
                    f"physics diverged at t={when:.4f} s ({what}, MuJoCo warning)"
                )
        raise SimulationError(f"physics diverged at t={when:.4f} s (non-finite state)")

    def _eq_rows(self, eq: int) -> int:
        """First constraint row of an active equality, or -1 if it has fewer than 3 rows.

        MuJoCo puts the equality rows first (``d.ne`` of them), each constraint's rows together;
        their ids are read once per step, on first use.
        """
        ids = self._eq_ids()
        if eq not in ids:
            return -1
        i = ids.index(eq)
        return i if i + 2 < len(ids) and ids[i + 2] == eq else -1

    def _eq_ids(self) -> list[int]:
        """This step's equality row ids (the first ``d.ne`` rows), read once per step."""
        if self._eq_start is None:
            d = self.data
            self._eq_start = d.efc_id[: d.ne].tolist()
        return self._eq_start

    def _update_pegs(self) -> None:
        d = self.data
        if d.ne == 0:
            return
        ids = self._eq_ids()
        for peg in self._peg_list:
            if peg.broken or peg.weld not in ids:
                continue  # broken, or asleep (a sleeping weld has no rows)
            i = self._eq_rows(peg.weld)
            if i < 0:
                continue
            f = d.efc_force[i : i + 3]
            if surely_below(f, self.config.peg_break_force):
                continue
            if math.sqrt(float(f @ f)) > self.config.peg_break_force:
                d.eq_active[peg.weld] = 0
                peg.broken = True
                peg.break_time = self.time
                self.events.append((self.time, "peg_break", peg.name))

    # -- queries --------------------------------------------------------------------------------

    def tip_pose(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip position [m] and rotation matrix in the board frame (from MuJoCo)."""
        a = self.arms[arm]
        d = self.data
        return d.site_xpos[a.tip_site].copy(), d.site_xmat[a.tip_site].reshape(3, 3).copy()

    def tip_pose_fk(self, arm: str) -> tuple[np.ndarray, np.ndarray]:
        """Tool-tip pose from the DH forward kinematics of the current joints (board frame)."""
        a = self.arms[arm]
        p, r = tip_pose(self.data.qpos[a.qadr])
        return a.rcm_pos + a.rcm_rot @ p, a.rcm_rot @ r

    def joint_positions(self, arm: str) -> np.ndarray:
        """The six joint values of an arm."""
        return self.data.qpos[self.arms[arm].qadr].copy()

    def jaw_angle(self, arm: str) -> float:
        """Measured jaw opening [rad]."""
        a = self.arms[arm]
        return float(self.data.qpos[a.jaw_qadr[0]] + self.data.qpos[a.jaw_qadr[1]])

    def holders(self, ring: str) -> frozenset[str]:
        """Arms whose grasp assist currently holds the ring."""
        i = self.ring_names.index(ring)
        return frozenset(a.name for a in self._arm_list if a.grasp_ring == i)

    def ring_points(self, ring: str) -> np.ndarray:
        """(RING_LINKS, 3) link start points [m]: the ring's polygon in loop order."""
        return self.data.xpos[self.rings[ring].bodies].copy()

    def at_rest(self, ring: str) -> bool:
        """True while the ring and every peg sleep (MuJoCo's island sleeping): nothing of the
        ring's state, nor its place on the pegs, can change until a touch wakes them."""
        awake = self.data.body_awake
        return not awake[self.rings[ring].bodies[0]] and not awake[self._peg_bodies].any()

    def ring_length(self, ring: str) -> float:
        """Current centreline length [m]: link chords, their stretch (slide joints), closure gap."""
        r = self.rings[ring]
        d = self.data
        half = B.RING_LINKS // 2
        a, b = r.bodies[half - 1], r.bodies[half]
        end = d.xpos[a] + d.xmat[a].reshape(3, 3)[:, 0] * B.RING_CHORD
        v = d.xpos[b] - end
        gap = math.sqrt(float(v.dot(v)))  # np.linalg.norm's own sum, without its checks
        return B.RING_LINKS * B.RING_CHORD + float(d.qpos[r.slide_qadr].sum()) + gap

    def ring_strain(self, ring: str) -> float:
        """Engineering strain of the ring's centreline (length / rest length - 1)."""
        return self.ring_length(ring) / (B.RING_LINKS * B.RING_CHORD) - 1.0

    def peg_state(self, peg: str) -> tuple[np.ndarray, float, bool]:
        """(top position [m], tilt from vertical [rad], weld broken) of a peg."""
        p = self.pegs[peg]
        d = self.data
        axis_z = d.xmat[p.body].reshape(3, 3)[:, 2]
        tilt = math.acos(max(-1.0, min(1.0, float(axis_z[2]))))
        return d.site_xpos[p.top_site].copy(), tilt, p.broken

    def peg_arrays(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Every peg's tilt from vertical [rad] and top displacement from rest [m], in
        ``peg_names`` order (:meth:`peg_state`, :meth:`peg_displacement`). While every peg sleeps
        they cannot move: what was read once is reused until one wakes."""
        if not self.data.body_awake[self._peg_bodies].any():
            if self._pegs_memo is None:
                self._pegs_memo = self._read_pegs()
            return self._pegs_memo
        self._pegs_memo = None
        return self._read_pegs()

    def _read_pegs(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        tilt = tuple(self.peg_state(p)[1] for p in self.peg_names)
        return tilt, tuple(self.peg_displacement(p) for p in self.peg_names)

    def peg_displacement(self, peg: str) -> float:
        """Distance [m] of a peg's top from its rest position."""
        top, _, _ = self.peg_state(peg)
        return float(np.linalg.norm(top - self.pegs[peg].rest_top))
