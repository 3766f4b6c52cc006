"""Master packets over UDP: telescale's own format (version 1) and the dVRK's sawSocketStreamer JSON.

**telescale master packet, version 1.** One UTF-8 JSON object per datagram, at most
:data:`MAX_PACKET` bytes, sent at up to 1 kHz::

    {"telescale": 1, "seq": 17, "t": 12.345, "session": "9f2c41d07a3be815",
     "arms": {"left": {"position": [0.01, 0.0, -0.02], "orientation": [1, 0, 0, 0],
                       "jaw": 0.6, "clutch": false},
              "right": {"position": [0.0, 0.0, 0.0]}},
     "end": false}

- ``telescale``: the format version, 1.
- ``seq``: an integer, 0 <= seq < 2^53, that every new packet of a sender increases. A packet whose
  ``seq`` is not above the last accepted one is a duplicate (equal) or reordered (below); one more
  than :data:`SEQ_WINDOW` above it is ``ahead`` (a session's first packet: above ``SEQ_WINDOW``).
  All are dropped, never adopted, so no packet can move the window out of a real client's reach.
- ``t``: the sender's clock [s], ``|t| <=`` :data:`MAX_TIME` (recorded, not used for ordering).
- ``session`` (optional): the session the trial named in its welcome (below).
- ``arms``: one or both of ``left`` and ``right``. ``position`` [m] in the master frame (axes as
  seen in the camera: x right, y away, z up; origin at the hand workspace centre), three numbers
  each within :data:`MAX_POSITION`, is required; ``orientation`` (w, x, y, z: four numbers, norm
  0.5-1.5, normalised on arrival), ``jaw`` [rad, within :data:`JAW_RANGE`] and ``clutch`` (true
  or false) keep their last values when left out (at first: the tool's orientation, 0.6 rad, not
  clutched).
- ``end`` (optional, true or false): the person is done; the trial ends.

Numbers are JSON numbers (not strings, not booleans), integers of at most 16 digits, finite;
objects carry no duplicate and no unknown keys; a datagram holds at most :data:`MAX_CONTAINERS`
objects and arrays, so nesting is bounded before the JSON parser sees it.

**Sessions.** A client starts a session with a hello, ``{"telescale": 1, "hello": NONCE, "seq":
0}`` (NONCE: 8-64 letters, digits, ``-`` or ``_``, new for every hello); the trial answers
``{"telescale": 1, "welcome": NONCE, "session": ID}`` to the hello's address. From then on only
packets of that session, from that address, are accepted, and their ``seq`` counts from the
hello's. Without a hello (the legacy path, loopback without a key only) the first accepted
packet's address is the session's.

**Signatures.** With a shared key (``--key-file``) every datagram, the welcome included, ends in
``\\n#hmac-sha256=`` and the HMAC-SHA256 of the bytes before it (64 hex digits): :func:`sign`.
The trial checks it before it parses anything; an unsigned or wrongly signed datagram is dropped.

**dVRK MTM (sawSocketStreamer).** The JSON the dVRK's socket streamer sends for an MTM, with its
``measured_cp`` (``MovingFrame`` MTML or MTMR, ``Position.Translation`` [m], ``Position.Rotation``
3x3, ``Timestamp`` [s], ``Valid``) and optionally ``gripper/measured_js`` (``Position``: the
gripper angle [rad], passed to the jaw). The arm is the moving frame's (MTML: left, MTMR: right);
order is by the ``Timestamp`` of each arm (equal: duplicate, older: reordered, more than
:data:`DVRK_WINDOW` s newer: ahead); an invalid pose (``Valid`` false) is dropped as malformed. It
cannot sign, so it is accepted only from loopback or from the addresses the trial allows. The MTM
base frame is turned into the master frame by a fixed rotation (:class:`DvrkFrames`, identity by
default); positions are taken relative to the first accepted one (the masters engage where the
hands are). No clutch is streamed: not clutched.

Everything that is not one of these is dropped and counted by reason (:class:`PacketCounts`),
never applied: parsing raises nothing but :class:`PacketError`.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from telescale import board as B
from telescale.task import rotation_quat

__all__ = [
    "FORMAT_VERSION",
    "MAX_PACKET",
    "REASONS",
    "SEQ_WINDOW",
    "ArmUpdate",
    "DvrkFrames",
    "PacketCounts",
    "PacketError",
    "encode",
    "encode_hello",
    "encode_welcome",
    "parse",
    "parse_welcome",
    "sign",
    "verify",
]

FORMAT_VERSION = 1
MAX_PACKET = 4096  # bytes: a packet of both arms is about 250
MAX_CONTAINERS = 24  # objects and arrays in one datagram: a packet of both arms has 8
MAX_POSITION = 1.0  # m from the master frame's origin, per axis
JAW_RANGE = (-math.pi, math.pi)  # rad; the slave clamps to the jaw's joint limits after this
MAX_TIME = 1.0e6  # s: the sender's clock and the dVRK's Timestamp
MAX_SEQ = 2**53
SEQ_WINDOW = 2000  # packets: a seq at most this far above the last accepted one (2 s at 1 kHz)
DVRK_WINDOW = 10.0  # s: a dVRK Timestamp at most this far after the last accepted one
MAX_DIGITS = 16
SIGNATURE = b"\n#hmac-sha256="
_NONCE = re.compile(r"^[A-Za-z0-9_-]{8,64}$")
REASONS = (
    "malformed",
    "duplicate",
    "reordered",
    "oversized",
    "ahead",
    "session",
    "unsigned",
    "bad_signature",
    "not_allowed",
)


class PacketError(ValueError):
    """Why a packet was dropped: ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass
class PacketCounts:
    """Packets accepted and dropped, by reason; ``hellos``: sessions started."""

    accepted: int = 0
    malformed: int = 0
    duplicate: int = 0
    reordered: int = 0
    oversized: int = 0
    ahead: int = 0
    session: int = 0
    unsigned: int = 0
    bad_signature: int = 0
    not_allowed: int = 0
    hellos: int = 0

    def drop(self, reason: str) -> None:
        """Count one dropped packet."""
        setattr(self, reason, getattr(self, reason) + 1)

    @property
    def dropped(self) -> int:
        """All dropped packets."""
        return sum(getattr(self, r) for r in REASONS)

    def to_dict(self) -> dict[str, int]:
        """A JSON-ready dict."""
        return {"accepted": self.accepted, **{r: getattr(self, r) for r in REASONS},
                "hellos": self.hellos}  # fmt: skip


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


# -- signatures ------------------------------------------------------------------------------------


def sign(payload: bytes, key: bytes) -> bytes:
    """``payload`` with its HMAC-SHA256 under ``key`` appended (the datagram a keyed trial takes)."""
    mac = hmac.new(key, payload, hashlib.sha256).hexdigest().encode()
    return payload + SIGNATURE + mac


def verify(data: bytes, key: bytes | None) -> tuple[bytes, bool]:
    """``(payload, signed)``: the bytes before a signature and whether one was there and held.
    With a key, a signature that does not hold raises ``bad_signature``; none at all is
    ``signed=False`` (the caller decides: a dVRK stream from an allowed address needs none)."""
    head, sep, mac = data.rpartition(SIGNATURE)
    if not sep:
        return data, False
    if key is None:
        return head, False  # nothing to check it against: read as unsigned
    want = hmac.new(key, head, hashlib.sha256).hexdigest().encode()
    if len(mac) != len(want) or not hmac.compare_digest(mac, want):
        raise PacketError("bad_signature", "the HMAC does not match the key")
    return head, True


# -- strict JSON -----------------------------------------------------------------------------------


def _int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_DIGITS:
        raise PacketError("malformed", f"an integer of {len(text)} digits")
    return int(text)


def _float(text: str) -> float:
    if len(text) > 40:
        raise PacketError("malformed", f"a number of {len(text)} characters")
    x = float(text)
    if not math.isfinite(x):
        raise PacketError("malformed", f"{text} is not a finite number")
    return x


def _constant(text: str):
    raise PacketError("malformed", f"{text} is not a number")


def _pairs(pairs: list[tuple[str, object]]) -> dict:
    d = dict(pairs)
    if len(d) != len(pairs):
        raise PacketError("malformed", "an object repeats a key")
    return d


def _json(payload: bytes):
    if payload.count(b"[") + payload.count(b"{") > MAX_CONTAINERS:
        raise PacketError("malformed", f"more than {MAX_CONTAINERS} objects and arrays")
    try:
        text = payload.decode("utf-8")
        return json.loads(
            text,
            parse_int=_int,
            parse_float=_float,
            parse_constant=_constant,
            object_pairs_hook=_pairs,
        )
    except PacketError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError, OverflowError):
        raise PacketError("malformed", "not UTF-8 JSON") from None


# -- values ----------------------------------------------------------------------------------------


def _number(v, what: str, lo: float, hi: float) -> float:
    if type(v) not in (int, float):  # not bool, not str, not a list
        raise PacketError("malformed", f"{what}={_short(v)}: expected a number")
    x = float(v)
    if not lo <= x <= hi:
        raise PacketError("malformed", f"{what}={x!r}: expected {lo:g} to {hi:g}")
    return x


def _numbers(v, n: int, what: str, bound: float) -> np.ndarray:
    if type(v) is not list or len(v) != n:
        raise PacketError("malformed", f"{what}={_short(v)}: expected a list of {n} numbers")
    return np.array([_number(x, what, -bound, bound) for x in v])


def _short(v) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _position(values) -> np.ndarray:
    return _numbers(values, 3, "position", MAX_POSITION)


def _quat(values) -> np.ndarray:
    q = _numbers(values, 4, "orientation", 1.5)
    n = math.sqrt(float(q @ q))
    if not 0.5 < n < 1.5:
        raise PacketError("malformed", f"orientation {q.tolist()} is not a unit quaternion")
    return q / n


def _jaw(value) -> float:
    return _number(value, "jaw", *JAW_RANGE)


def _bool(value, what: str) -> bool:
    if type(value) is not bool:
        raise PacketError("malformed", f"{what}={_short(value)}: expected true or false")
    return value


def _seq(value) -> int:
    if type(value) is not int or not 0 <= value < MAX_SEQ:
        raise PacketError("malformed", f"seq={_short(value)}: expected an integer 0 to 2^53")
    return value


def _rot_to_quat(r: np.ndarray) -> np.ndarray:
    """A proper rotation matrix to a unit quaternion (w, x, y, z)."""
    if np.abs(r @ r.T - np.eye(3)).max() > 1e-3 or np.linalg.det(r) < 0.99:
        raise PacketError("malformed", "measured_cp Rotation is not a rotation matrix")
    q = rotation_quat(r)
    return q / np.linalg.norm(q)


@dataclass
class Parsed:
    """A parsed packet: its order key per arm, the updates and whether the person is done;
    ``hello``: the nonce of a hello (no updates); ``session``: the session it names."""

    order: dict[str, float]
    updates: dict[str, ArmUpdate]
    end: bool = False
    source: str = "telescale"
    hello: str | None = None
    session: str | None = None


def _telescale(doc: dict) -> Parsed:
    if doc.get("telescale") != FORMAT_VERSION or type(doc.get("telescale")) is not int:
        raise PacketError("malformed", f"telescale={_short(doc.get('telescale'))}: expected 1")
    if "hello" in doc:
        if set(doc) - {"telescale", "hello", "seq", "t"}:
            raise PacketError("malformed", f"a hello with fields {sorted(set(doc))}")
        nonce = doc["hello"]
        if type(nonce) is not str or not _NONCE.match(nonce):
            raise PacketError("malformed", f"hello={_short(nonce)}: expected 8-64 of [A-Za-z0-9_-]")
        seq = _seq(doc.get("seq", 0))
        if "t" in doc:
            _number(doc["t"], "t", -MAX_TIME, MAX_TIME)
        return Parsed({"*": float(seq)}, {}, hello=nonce)
    extra = set(doc) - {"telescale", "seq", "t", "arms", "end", "session"}
    if extra:
        raise PacketError("malformed", f"unknown fields {sorted(extra)[:4]}")
    seq = _seq(doc.get("seq"))
    if "t" in doc:
        _number(doc["t"], "t", -MAX_TIME, MAX_TIME)
    session = doc.get("session")
    if session is not None and (type(session) is not str or not _NONCE.match(session)):
        raise PacketError("malformed", f"session={_short(session)}: expected a session id")
    arms = doc.get("arms", {})
    if type(arms) is not dict or set(arms) - set(B.ARMS):
        raise PacketError("malformed", "arms: expected an object with left and/or right")
    end = _bool(doc.get("end", False), "end")
    updates = {}
    for arm, a in arms.items():
        if (
            type(a) is not dict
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
        clutch = _bool(a["clutch"], f"arms.{arm}.clutch") if "clutch" in a else None
        updates[arm] = ArmUpdate(
            _position(a["position"]),
            _quat(a["orientation"]) if "orientation" in a else None,
            _jaw(a["jaw"]) if "jaw" in a else None,
            clutch,
        )
    if not updates and not end:
        raise PacketError("malformed", "no arm and no end")
    return Parsed({"*": float(seq)}, updates, end, session=session)


def _dvrk(doc: dict, frames: DvrkFrames) -> Parsed:
    cp = doc["measured_cp"]
    if type(cp) is not dict:
        raise PacketError("malformed", "measured_cp: expected an object")
    frame = cp.get("MovingFrame")
    arm = frames.arm_of_frame.get(frame) if type(frame) is str else None
    if arm is None:
        raise PacketError(
            "malformed", f"measured_cp.MovingFrame={_short(frame)}: expected MTML or MTMR"
        )
    if cp.get("Valid") is False:
        raise PacketError("malformed", "measured_cp is not Valid")
    pose = cp.get("Position")
    if type(pose) is not dict:
        raise PacketError("malformed", "measured_cp.Position: expected Rotation and Translation")
    stamp = _number(cp.get("Timestamp"), "measured_cp.Timestamp", -MAX_TIME, MAX_TIME)
    rot = pose.get("Rotation")
    if type(rot) is list and len(rot) == 3 and all(type(r) is list for r in rot):
        rot = [x for r in rot for x in r]  # the streamer's rows
    rot = _numbers(rot, 9, "measured_cp.Position.Rotation", 1.5).reshape(3, 3)
    trans = _numbers(pose.get("Translation"), 3, "measured_cp.Position.Translation", 10.0)
    base = np.array(frames.rotation[arm], dtype=float)
    jaw = None
    gripper = doc.get("gripper/measured_js")
    if gripper is not None:
        if type(gripper) is not dict:
            raise PacketError("malformed", "gripper/measured_js: expected an object")
        if gripper.get("Valid", True) is not False:
            g = gripper.get("Position")
            jaw = _jaw(g[0] if type(g) is list and len(g) == 1 else g)
    q = _rot_to_quat(base @ rot)
    pos = base @ trans
    if np.abs(pos).max() > 10.0:
        raise PacketError("malformed", "measured_cp Translation beyond 10 m")
    return Parsed({arm: stamp}, {arm: ArmUpdate(pos, q, jaw, None)}, source="dvrk")


def is_dvrk(payload: bytes) -> bool:
    """Whether a datagram claims to be the dVRK streamer's (checked before any parsing, to
    decide whether it may come unsigned)."""
    return b'"measured_cp"' in payload


def parse(data: bytes, frames: DvrkFrames | None = None) -> Parsed:
    """Parse one datagram's payload (its signature, if any, already checked and removed by
    :func:`verify`); raise :class:`PacketError` with the reason it is dropped, and nothing else."""
    if len(data) > MAX_PACKET:
        raise PacketError("oversized", f"{len(data)} bytes (at most {MAX_PACKET})")
    doc = _json(data)
    if type(doc) is not dict:
        raise PacketError("malformed", "not a JSON object")
    try:
        if "measured_cp" in doc:
            return _dvrk(doc, frames or DvrkFrames())
        return _telescale(doc)
    except PacketError:
        raise
    except (TypeError, ValueError, KeyError, IndexError, OverflowError, RecursionError) as e:
        raise PacketError("malformed", type(e).__name__) from None


def encode(
    seq: int,
    t: float,
    arms: dict[str, dict],
    end: bool = False,
    session: str | None = None,
    key: bytes | None = None,
) -> bytes:
    """A telescale packet (version 1): ``arms`` maps left/right to position [, orientation, jaw,
    clutch] as plain lists and numbers; signed when a key is given."""
    doc: dict = {"telescale": FORMAT_VERSION, "seq": int(seq), "t": float(t), "arms": arms}
    if end:
        doc["end"] = True
    if session is not None:
        doc["session"] = session
    out = json.dumps(doc, separators=(",", ":"), allow_nan=False).encode()
    return sign(out, key) if key is not None else out


def encode_hello(nonce: str, seq: int = 0, key: bytes | None = None) -> bytes:
    """A hello that starts a session (a fresh ``nonce`` per hello)."""
    out = json.dumps({"telescale": FORMAT_VERSION, "hello": nonce, "seq": int(seq)}).encode()
    return sign(out, key) if key is not None else out


def encode_welcome(nonce: str, session: str, key: bytes | None = None) -> bytes:
    """The trial's answer to a hello: the session id the client's packets carry from then on."""
    out = json.dumps({"telescale": FORMAT_VERSION, "welcome": nonce, "session": session}).encode()
    return sign(out, key) if key is not None else out


def parse_welcome(data: bytes, nonce: str, key: bytes | None = None) -> str | None:
    """The session id of a welcome that answers ``nonce`` (signed with ``key`` if given), or
    None for anything else."""
    try:
        payload, signed = verify(data, key)
        if key is not None and not signed:
            return None
        doc = _json(payload)
    except PacketError:
        return None
    if type(doc) is not dict or doc.get("welcome") != nonce:
        return None
    session = doc.get("session")
    return session if type(session) is str and _NONCE.match(session) else None
