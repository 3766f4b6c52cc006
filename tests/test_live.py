"""Live teleoperation: master packets, the network operator, the real-time loop."""

import json
import math
import socket
import threading
import time

import numpy as np
import pytest

from telescale import preset
from telescale.live import NetworkOperator, encode, parse, run_paced
from telescale.live.packets import MAX_PACKET, DvrkFrames, PacketError
from telescale.observers import TimeSeriesLog
from telescale.trial import TrialConfig, run_trial

# The shape the dVRK's sawSocketStreamer sends for an MTM (its README's example, values ours).
DVRK = {
    "gripper/measured_js": {
        "Name": ["gripper"],
        "Position": [0.4],
        "Timestamp": 19.7,
        "Valid": True,
    },
    "measured_cp": {
        "AutomaticTimestamp": False,
        "MovingFrame": "MTMR",
        "Position": {
            "Rotation": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
            "Translation": [0.01, -0.36, -0.13],
        },
        "ReferenceFrame": "MTMR_base",
        "Timestamp": 19.699,
        "Valid": True,
    },
}


def test_a_telescale_packet_round_trips():
    p = parse(encode(3, 1.5, {"left": {"position": [0.01, 0, -0.02], "jaw": 0.2, "clutch": True}}))
    u = p.updates["left"]
    assert p.order == {"*": 3.0} and not p.end
    np.testing.assert_array_equal(u.position, [0.01, 0, -0.02])
    assert u.jaw == 0.2 and u.clutch is True and u.quat is None


def test_a_dvrk_mtm_packet_gives_the_arm_pose_and_gripper():
    p = parse(json.dumps(DVRK).encode())
    (arm,) = p.updates
    u = p.updates[arm]
    assert arm == "right" and p.order == {"right": 19.699} and u.jaw == 0.4
    np.testing.assert_allclose(u.position, [0.01, -0.36, -0.13])
    # The quaternion is the rotation's: rotate x by it and compare with the matrix's first column.
    w, x, y, z = u.quat
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(r, DVRK["measured_cp"]["Position"]["Rotation"], atol=1e-12)
    turned = parse(
        json.dumps(DVRK).encode(),
        DvrkFrames(
            rotation={"left": np.eye(3).tolist(), "right": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}
        ),
    )
    np.testing.assert_allclose(turned.updates["right"].position, [0.36, 0.01, -0.13])


@pytest.mark.parametrize(
    "data, reason",
    [
        (b"\xff\xfe", "malformed"),
        (b"[1, 2]", "malformed"),
        (b'{"telescale": 2, "seq": 1, "arms": {}}', "malformed"),
        (encode(1, 0.0, {"middle": {"position": [0, 0, 0]}}), "malformed"),
        (b'{"telescale":1,"seq":1,"arms":{"left":{"position":[0,0,Infinity]}}}', "malformed"),
        (encode(1, 0.0, {"left": {"position": [2.0, 0, 0]}}), "malformed"),
        (
            encode(1, 0.0, {"left": {"position": [0, 0, 0], "orientation": [0, 0, 0, 0]}}),
            "malformed",
        ),
        (encode(1, 0.0, {"left": {"position": [0, 0, 0], "jaw": 9.0}}), "malformed"),
        (encode(1, 0.0, {"left": {"position": [0, 0, 0], "clutch": 1}}), "malformed"),
        (b'{"telescale": 1, "seq": -1, "arms": {"left": {"position": [0, 0, 0]}}}', "malformed"),
        (
            json.dumps({**DVRK, "measured_cp": {**DVRK["measured_cp"], "Valid": False}}).encode(),
            "malformed",
        ),
        (
            json.dumps(
                {**DVRK, "measured_cp": {**DVRK["measured_cp"], "MovingFrame": "PSM1"}}
            ).encode(),
            "malformed",
        ),
        (b" " * (MAX_PACKET + 1), "oversized"),
    ],
)
def test_bad_packets_are_refused_with_their_reason(data, reason):
    with pytest.raises(PacketError) as e:
        parse(data)
    assert e.value.reason == reason


def test_the_listener_binds_to_loopback_unless_told_otherwise():
    op = NetworkOperator(port=0)
    try:
        assert op.address[0] == "127.0.0.1"
    finally:
        op.close()


def _send_stream(address, duration, stop):
    """A scripted person: the left hand circles, the right hand lowers, the jaw closes; and
    among the good packets, one of each kind of bad one, every 50 packets."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent = {"good": 0, "malformed": 0, "duplicate": 0, "reordered": 0, "oversized": 0}
    t0 = time.perf_counter()
    seq = 0
    while not stop.is_set() and time.perf_counter() - t0 < duration:
        t = time.perf_counter() - t0
        seq += 1
        arms = {
            "left": {
                "position": [0.02 * math.sin(2 * t), 0.02 * (1 - math.cos(2 * t)), 0.0],
                "jaw": 0.6 if t < 1.0 else -0.3,
            },
            "right": {"position": [0.0, 0.0, -0.03 * min(t, 1.0)], "clutch": 1.2 < t < 1.5},
        }
        good = encode(seq, t, arms)
        sock.sendto(good, address)
        sent["good"] += 1
        if seq % 50 == 0:
            sock.sendto(good, address)  # the same packet again
            sock.sendto(encode(seq - 10, t, arms), address)  # an old one, late
            sock.sendto(b'{"telescale": 1, "seq": "x"}', address)
            sock.sendto(b"{" + b" " * MAX_PACKET + b"}", address)
            for k in ("duplicate", "reordered", "malformed", "oversized"):
                sent[k] += 1
        time.sleep(0.004)  # 250 packets per second
    sock.close()
    return sent


def test_a_streamed_person_is_applied_live_and_replays_bit_for_bit(tmp_path):
    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=0.25, time_limit=2.5)
    op = NetworkOperator(port=0)
    stop, result = threading.Event(), {}
    sender = threading.Thread(target=lambda: result.update(_send_stream(op.address, 2.4, stop)))
    live: dict = {}
    sender.start()
    try:
        _, outcome, stats = run_paced(cfg, op, [TimeSeriesLog(live)])
    finally:
        stop.set()
        sender.join()
        op.close()
    sent = result
    c = op.counts
    assert (c.duplicate, c.reordered, c.malformed, c.oversized) == (
        sent["duplicate"],
        sent["reordered"],
        sent["malformed"],
        sent["oversized"],
    )
    assert c.accepted == sent["good"] > 300
    # Paced to the wall clock, whatever the host's speed: no tick before it was due, and behind
    # real time only by the lateness the stats report.
    assert stats.ticks == 2500 and stats.achieved_hz <= stats.target_hz * (1 + 1e-9)
    assert stats.wall_seconds <= stats.ticks / stats.target_hz + stats.worst_lateness_s + 0.1
    moved = np.ptp(live["slave_target_left"], axis=0).max()
    assert moved > 0.004  # c = 0.2 of a 4 cm circle
    # The same person, replayed from the CSV the live trial saved: the same slave motion.
    path = tmp_path / "person.csv"
    op.save_replay(str(path))
    replayed: dict = {}
    again = run_trial(
        TrialConfig(
            scaling=cfg.scaling,
            delay_s=cfg.delay_s,
            time_limit=cfg.time_limit,
            operator="replay",
            master_file=str(path),
        ),
        log=replayed,
    )
    for key in ("slave_target_left", "slave_target_right", "tip_left", "tip_right", "jaw_left"):
        np.testing.assert_array_equal(live[key], replayed[key], err_msg=key)
    assert again.weighted_error == outcome.weighted_error


def test_the_live_windows_one_frame_log_renders_like_a_trial_log():
    """The window draws through telescale.render with a one-frame log: it must keep up with the
    StateLog interface (the slow window test runs it on a virtual screen; this runs headless)."""
    from telescale.live.view import _OneFrame
    from telescale.render import GLUnavailable, TrialRenderer, ensure_gl
    from telescale.world import World

    try:
        ensure_gl()
    except GLUnavailable:  # pragma: no cover - depends on the machine
        pytest.skip("no offscreen OpenGL backend")
    log = _OneFrame()
    log.qpos = World().data.qpos.copy()[None]
    with TrialRenderer(log, "operator", 160, 90) as r:
        img = r.frame(0)
    assert img.shape == (90, 160, 3) and img.std() > 5
