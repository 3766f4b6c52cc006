"""Master packets over UDP: telescale's own format (version 1) and the dVRK's sawSocketStreamer JSON.

**telescale master packet, version 1.** One UTF-8 JSON object per datagram, at most
:data:`MAX_PACKET` bytes, sent at up to 1 kHz::

    {"telescale": 1, "seq": 17, "t": 12.345,
     "arms": {"left": {"position": [0.01, 0.0, -0.02], "orientation": [1, 0, 0, 0],
                       "jaw": 0.6, "clutch": false},
              "right": {"position": [0.0, 0.0, 0.0]}},
     "end": false}

- ``telescale``: the format version, 1.
- ``seq``: an integer >= 0 that every new packet of a sender increases. A packet whose ``seq`` is
  not above the last accepted one is a duplicate (equal) or reordered (below) and is dropped.
- ``t``: the sender's clock [s] (recorded, not used for ordering).
- ``arms``: one or both of ``left`` and ``right``. ``position`` [m] in the master frame (axes as
  seen in the camera: x right, y away, z up; origin at the hand workspace centre, |x| <= 1 m) is
  required; ``orientation`` (w, x, y, z, normalised on arrival), ``jaw`` [rad, |jaw| <= pi] and
  ``clutch`` keep their last values when left out (at first: the tool's orientation, 0.6 rad,
  not clutched).
- ``end`` (optional): the person is done; the trial ends.

**dVRK MTM (sawSocketStreamer).** The JSON the dVRK's socket streamer sends for an MTM, with its
``measured_cp`` (``MovingFrame`` MTML or MTMR, ``Position.Translation`` [m], ``Position.Rotation``
3x3, ``Timestamp`` [s], ``Valid``) and optionally ``gripper/measured_js`` (``Position``: the
gripper angle [rad], passed to the jaw). The arm is the moving frame's (MTML: left, MTMR: right);
order is by the ``Timestamp`` of each arm (equal: duplicate, older: reordered); an invalid pose
(``Valid`` false) is dropped as malformed. The MTM base frame is turned into the master frame by a
fixed rotation (:class:`DvrkFrames`, identity by default); positions are taken relative to the
first accepted one (the masters engage where the hands are). No clutch is streamed: not clutched.

Everything that is not one of these, is too large, or carries a non-finite or out-of-range value
is dropped and counted by reason (:class:`PacketCounts`), never applied.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from telescale import board as B
from telescale.task import rotation_quat

__all__ = [
    "FORMAT_VERSION",
    "MAX_PACKET",
    "ArmUpdate",
    "DvrkFrames",
    "PacketCounts",
    "PacketError",
    "encode",
    "parse",
]

FORMAT_VERSION = 1
MAX_PACKET = 4096  # bytes: a packet of both arms is about 250
MAX_POSITION = 1.0  # m from the master frame's origin
_REASONS = ("malformed", "duplicate", "reordered", "oversized")


class PacketError(ValueError):
    """Why a packet was dropped: ``reason`` is one of malformed, duplicate, reordered, oversized."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass
class PacketCounts:
    """Packets accepted and dropped, by reason."""

    accepted: int = 0
    malformed: int = 0
    duplicate: int = 0
    reordered: int = 0
    oversized: int = 0

    def drop(self, reason: str) -> None:
        """Count one dropped packet."""
        setattr(self, reason, getattr(self, reason) + 1)

    @property
    def dropped(self) -> int:
        """All dropped packets."""
        return sum(getattr(self, r) for r in _REASONS)

    def to_dict(self) -> dict[str, int]:
        """A JSON-ready dict."""
        return {"accepted": self.accepted, **{r: getattr(self, r) for r in _REASONS}}


@dataclass(frozen=True)
class ArmUpdate:
    """What one packet says of one arm (None: keep the last value)."""

    position: np.ndarray
    quat: np.ndarray | None = None
    jaw: float | None = None
    clutch: bool | None = None


@dataclass(frozen=True)
class DvrkFrames:
    """From an MTM's base frame to the master frame, per arm: a rotation (3x3, row major)."""

    rotation: dict[str, tuple[tuple[float, ...], ...]] = field(
        default_factory=lambda: {a: ((1, 0, 0), (0, 1, 0), (0, 0, 1)) for a in B.ARMS}
    )
    arm_of_frame: dict[str, str] = field(default_factory=lambda: {"MTML": "left", "MTMR": "right"})


def _finite(values, n: int, what: str) -> np.ndarray:
    try:
        a = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise PacketError("malformed", f"{what} is not {n} numbers") from None
    if a.size != n or not np.isfinite(a).all():
        raise PacketError("malformed", f"{what} is not {n} finite numbers")
    return a


def _position(values) -> np.ndarray:
    p = _finite(values, 3, "position")
    if np.abs(p).max() > MAX_POSITION:
        raise PacketError("malformed", f"position {p.tolist()} is more than 1 m from the origin")
    return p


def _quat(values) -> np.ndarray:
    q = _finite(values, 4, "orientation")
    n = math.sqrt(float(q @ q))
    if not 0.5 < n < 1.5:
        raise PacketError("malformed", f"orientation {q.tolist()} is not a unit quaternion")
    return q / n


def _jaw(value) -> float:
    j = _finite([value], 1, "jaw")[0]
    if abs(j) > math.pi:
        raise PacketError("malformed", f"jaw {j} is beyond +-pi rad")
    return float(j)


def _rot_to_quat(r: np.ndarray) -> np.ndarray:
    """A proper rotation matrix to a unit quaternion (w, x, y, z)."""
    if np.abs(r @ r.T - np.eye(3)).max() > 1e-3 or np.linalg.det(r) < 0.99:
        raise PacketError("malformed", "measured_cp Rotation is not a rotation matrix")
    q = rotation_quat(r)
    return q / np.linalg.norm(q)


@dataclass
class Parsed:
    """A parsed packet: its order key per arm, the updates and whether the person is done."""

    order: dict[str, float]
    updates: dict[str, ArmUpdate]
    end: bool = False
    source: str = "telescale"


def _telescale(doc: dict) -> Parsed:
    if doc.get("telescale") != FORMAT_VERSION:
        raise PacketError("malformed", f"telescale={doc.get('telescale')!r}: expected version 1")
    extra = set(doc) - {"telescale", "seq", "t", "arms", "end"}
    if extra:
        raise PacketError("malformed", f"unknown fields {sorted(extra)}")
    seq = doc.get("seq")
    if not isinstance(seq, int) or isinstance(seq, bool) or seq < 0:
        raise PacketError("malformed", f"seq={seq!r}: expected an integer >= 0")
    if "t" in doc:
        _finite([doc["t"]], 1, "t")
    arms = doc.get("arms", {})
    if not isinstance(arms, dict) or set(arms) - set(B.ARMS):
        raise PacketError("malformed", "arms: expected an object with left and/or right")
    end = doc.get("end", False)
    if not isinstance(end, bool):
        raise PacketError("malformed", f"end={end!r}: expected true or false")
    updates = {}
    for arm, a in arms.items():
        if (
            not isinstance(a, dict)
            or "position" not in a
            or set(a)
            - {
                "position",
                "orientation",
                "jaw",
                "clutch",
            }
        ):
            raise PacketError(
                "malformed", f"arms.{arm}: expected position [, orientation, jaw, clutch]"
            )
        clutch = a.get("clutch")
        if clutch is not None and not isinstance(clutch, bool):
            raise PacketError("malformed", f"arms.{arm}.clutch={clutch!r}: expected true or false")
        updates[arm] = ArmUpdate(
            _position(a["position"]),
            _quat(a["orientation"]) if "orientation" in a else None,
            _jaw(a["jaw"]) if "jaw" in a else None,
            clutch,
        )
    if not updates and not end:
        raise PacketError("malformed", "no arm and no end")
    return Parsed({"*": float(seq)}, updates, end)


def _dvrk(doc: dict, frames: DvrkFrames) -> Parsed:
    cp = doc["measured_cp"]
    if not isinstance(cp, dict):
        raise PacketError("malformed", "measured_cp: expected an object")
    arm = frames.arm_of_frame.get(cp.get("MovingFrame"))
    if arm is None:
        raise PacketError(
            "malformed", f"measured_cp.MovingFrame={cp.get('MovingFrame')!r}: expected MTML or MTMR"
        )
    if cp.get("Valid") is False:
        raise PacketError("malformed", "measured_cp is not Valid")
    pose = cp.get("Position")
    if not isinstance(pose, dict):
        raise PacketError("malformed", "measured_cp.Position: expected Rotation and Translation")
    stamp = _finite([cp.get("Timestamp")], 1, "measured_cp.Timestamp")[0]
    rot = _finite(pose.get("Rotation"), 9, "measured_cp.Position.Rotation").reshape(3, 3)
    trans = _finite(pose.get("Translation"), 3, "measured_cp.Position.Translation")
    base = np.array(frames.rotation[arm], dtype=float)
    jaw = None
    gripper = doc.get("gripper/measured_js")
    if gripper is not None:
        if not isinstance(gripper, dict):
            raise PacketError("malformed", "gripper/measured_js: expected an object")
        if gripper.get("Valid", True) is not False:
            jaw = _jaw(_finite(gripper.get("Position"), 1, "gripper/measured_js.Position")[0])
    q = _rot_to_quat(base @ rot)
    return Parsed({arm: float(stamp)}, {arm: ArmUpdate(base @ trans, q, jaw, None)}, source="dvrk")


def parse(data: bytes, frames: DvrkFrames | None = None) -> Parsed:
    """Parse one datagram; raise :class:`PacketError` with the reason it is dropped."""
    if len(data) > MAX_PACKET:
        raise PacketError("oversized", f"{len(data)} bytes (at most {MAX_PACKET})")
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError):
        raise PacketError("malformed", "not UTF-8 JSON") from None
    if not isinstance(doc, dict):
        raise PacketError("malformed", "not a JSON object")
    if "measured_cp" in doc:
        return _dvrk(doc, frames or DvrkFrames())
    return _telescale(doc)


def encode(seq: int, t: float, arms: dict[str, dict], end: bool = False) -> bytes:
    """A telescale packet (version 1): ``arms`` maps left/right to position [, orientation, jaw,
    clutch] as plain lists and numbers."""
    doc: dict = {"telescale": FORMAT_VERSION, "seq": int(seq), "t": float(t), "arms": arms}
    if end:
        doc["end"] = True
    return json.dumps(doc, separators=(",", ":")).encode()
