"""Hostile input on every door: master packets (the schema, sessions, keys, floods), signals in
trials and studies, and command lines that would overwrite or half-write (issue 49's cases)."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from telescale.errors import ConfigError
from telescale.live import NetworkOperator
from telescale.live.packets import (
    MAX_PACKET,
    SEQ_WINDOW,
    PacketError,
    encode,
    encode_hello,
    parse,
    parse_welcome,
    sign,
    verify,
)

ROOT = Path(__file__).resolve().parents[1]
BIG = "1" + "0" * 400  # a 401-digit integer
ARM = {"position": [0.01, 0.0, -0.02]}


def _doc(**over) -> bytes:
    d = {"telescale": 1, "seq": 1, "t": 0.5, "arms": {"left": dict(ARM)}}
    d.update(over)
    return json.dumps(d).encode()


HOSTILE = {
    "huge seq": f'{{"telescale":1,"seq":{BIG},"arms":{{"left":{{"position":[0,0,0]}}}}}}'.encode(),
    "huge t": f'{{"telescale":1,"seq":1,"t":{BIG},"arms":{{"left":{{"position":[0,0,0]}}}}}}'.encode(),
    "huge position": f'{{"telescale":1,"seq":1,"arms":{{"left":{{"position":[{BIG},0,0]}}}}}}'.encode(),
    "huge jaw": f'{{"telescale":1,"seq":1,"arms":{{"left":{{"position":[0,0,0],"jaw":{BIG}}}}}}}'.encode(),
    "1e400": b'{"telescale":1,"seq":1,"arms":{"left":{"position":[1e400,0,0]}}}',
    "NaN": b'{"telescale":1,"seq":1,"arms":{"left":{"position":[NaN,0,0]}}}',
    "Infinity jaw": b'{"telescale":1,"seq":1,"arms":{"left":{"position":[0,0,0],"jaw":-Infinity}}}',
    "nested brackets": b"[" * 1000 + b"]" * 1000,
    "nested objects": b'{"a":' * 600 + b"1" + b"}" * 600,
    "seq 2^62": _doc(seq=2**62),
    "seq negative": _doc(seq=-1),
    "seq float": _doc(seq=1.0),
    "seq bool": _doc(seq=True),
    "seq string": _doc(seq="1"),
    "position nested": _doc(arms={"left": {"position": [[0.1], [0.1], [0.1]]}}),
    "position strings": _doc(arms={"left": {"position": ["0.1", "0", "0"]}}),
    "position bools": _doc(arms={"left": {"position": [True, False, True]}}),
    "position short": _doc(arms={"left": {"position": [0.1, 0.0]}}),
    "position object": _doc(arms={"left": {"position": {"x": 0}}}),
    "position far": _doc(arms={"left": {"position": [2.0, 0, 0]}}),
    "jaw string": _doc(arms={"left": {**ARM, "jaw": "0.5"}}),
    "jaw bool": _doc(arms={"left": {**ARM, "jaw": True}}),
    "jaw list": _doc(arms={"left": {**ARM, "jaw": [0.5]}}),
    "orientation strings": _doc(arms={"left": {**ARM, "orientation": ["1", "0", "0", "0"]}}),
    "orientation nested": _doc(arms={"left": {**ARM, "orientation": [[1, 0], [0, 0]]}}),
    "orientation zero": _doc(arms={"left": {**ARM, "orientation": [0, 0, 0, 0]}}),
    "clutch number": _doc(arms={"left": {**ARM, "clutch": 1}}),
    "end string": _doc(end="yes"),
    "unknown field": _doc(extra=1),
    "unknown arm": _doc(arms={"middle": dict(ARM)}),
    "duplicate key": b'{"telescale":1,"seq":1,"seq":2,"arms":{"left":{"position":[0,0,0]}}}',
    "version 2": _doc(telescale=2),
    "version true": _doc(telescale=True),
    "not json": b"\x00\xff\xfe garbage",
    "not utf-8": b'{"telescale":1,"seq":1,"arms":{"left":{"position":[0,0,0]}},"x":"\xff"}',
    "a list": b"[1, 2, 3]",
    "a string": b'"hello"',
    "empty": b"",
    "oversized": b"{" + b" " * MAX_PACKET + b"}",
    "dvrk huge stamp": json.dumps({"measured_cp": {"MovingFrame": "MTML", "Timestamp": 1e300,
        "Position": {"Rotation": [1, 0, 0, 0, 1, 0, 0, 0, 1], "Translation": [0, 0, 0]}}}).encode(),
    "dvrk big int stamp": (
        '{"measured_cp":{"MovingFrame":"MTML","Timestamp":' + BIG + ',"Position":{"Rotation":'
        "[1,0,0,0,1,0,0,0,1],\"Translation\":[0,0,0]}}}"
    ).encode(),
    "dvrk string rotation": json.dumps({"measured_cp": {"MovingFrame": "MTML", "Timestamp": 1,
        "Position": {"Rotation": "eye", "Translation": [0, 0, 0]}}}).encode(),
    "dvrk not a rotation": json.dumps({"measured_cp": {"MovingFrame": "MTML", "Timestamp": 1,
        "Position": {"Rotation": [2, 0, 0, 0, 1, 0, 0, 0, 1], "Translation": [0, 0, 0]}}}).encode(),
    "dvrk frame list": json.dumps({"measured_cp": {"MovingFrame": ["MTML"]}}).encode(),
    "hello short nonce": b'{"telescale":1,"hello":"ab"}',
    "hello with arms": b'{"telescale":1,"hello":"abcdefgh","arms":{}}',
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_a_hostile_packet_is_dropped_with_a_reason_and_nothing_else(name):
    with pytest.raises(PacketError) as e:
        parse(HOSTILE[name])
    assert e.value.reason in ("malformed", "oversized")


# -- fuzzing: any bytes, any JSON, any mutation of a good packet -----------------------------------

GOOD = [
    encode(7, 1.25, {"left": {"position": [0.01, 0.0, -0.02], "jaw": 0.3, "clutch": False},
                     "right": {"position": [0.0, 0.01, 0.0], "orientation": [1, 0, 0, 0]}}),
    encode_hello("abcdefgh12"),
    json.dumps({"measured_cp": {"MovingFrame": "MTMR", "Timestamp": 3.5, "Valid": True,
                "Position": {"Rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                             "Translation": [0.01, -0.3, -0.1]}},
                "gripper/measured_js": {"Position": [0.4]}}).encode(),
]  # fmt: skip
_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(
        st.sampled_from(["telescale", "seq", "t", "arms", "left", "right", "position", "jaw",
                         "orientation", "clutch", "end", "hello", "session", "measured_cp",
                         "Position", "Rotation", "Translation", "Timestamp", "MovingFrame"]),
        kids, max_size=5),
    max_leaves=20,
)  # fmt: skip


def _mutate(data: bytes, rng) -> bytes:
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 6))):
        op = int(rng.integers(4))
        i = int(rng.integers(len(b) + 1))
        if op == 0 and b:
            b[min(i, len(b) - 1)] = int(rng.integers(256))
        elif op == 1:
            b[i:i] = bytes([int(rng.integers(256))]) * int(rng.integers(1, 40))
        elif op == 2 and b:
            del b[i : i + int(rng.integers(1, 8))]
        else:
            b[i:i] = rng.choice([b"[", b"{", b'"', b"9" * 30, b"1e999", b"NaN", b",", b"-"])
    return bytes(b)


def _only_packet_errors(data: bytes, key: bytes | None = None) -> None:
    try:
        payload, _ = verify(data, key)
        parse(payload)
    except PacketError:
        pass


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(docs=st.lists(_json, min_size=10, max_size=10), seed=st.integers(0, 2**32 - 1))
def test_fuzzed_packets_raise_nothing_but_a_packet_error(docs, seed):
    # 400 examples x (10 JSON documents + 15 mutations) = 10^4 packets a run
    rng = np.random.default_rng(seed)
    for d in docs:
        _only_packet_errors(json.dumps(d).encode())
    for k in range(15):
        _only_packet_errors(_mutate(GOOD[k % len(GOOD)], rng), key=b"k" * 16 if k % 2 else None)


# -- sessions, windows and keys -------------------------------------------------------------------


class _Client:
    def __init__(self, op):
        self.addr = op.address
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(1.0)

    def send(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def close(self):
        self.sock.close()


def _drain(op, expect: int = 1) -> None:
    deadline = time.perf_counter() + 2.0
    while time.perf_counter() < deadline:
        op.poll()
        if sum(op.counts.to_dict().values()) >= expect:
            return
        time.sleep(0.002)


@pytest.fixture
def op():
    o = NetworkOperator(port=0)
    yield o
    o.close()


def _pos(op, arm="left"):
    return op._state[arm][0].tolist()


def test_a_spoofed_huge_seq_is_dropped_and_the_real_client_carries_on(op):
    c, spoof = _Client(op), _Client(op)
    c.send(encode(1, 0, {"left": {"position": [0.01, 0, 0]}}))
    _drain(op, 1)
    spoof.send(encode(2**40, 0, {"left": {"position": [0.3, 0.3, 0.3]}}))  # another sender
    c.send(encode(1 + SEQ_WINDOW + 1, 0, {"left": {"position": [0.2, 0, 0]}}))  # too far ahead
    _drain(op, 2)
    for s in range(2, 12):
        c.send(encode(s, 0, {"left": {"position": [0.01 * s, 0, 0]}}))
    _drain(op, 12)
    # the spoofer's packet is dropped unread (the socket is connected to the client) or as
    # another sender's: never applied
    assert op.counts.accepted == 11 and op.counts.ahead == 1 and op.counts.session <= 1
    assert _pos(op) == pytest.approx([0.11, 0, 0])
    c.close(), spoof.close()


def test_a_first_packet_far_ahead_is_not_adopted(op):
    c = _Client(op)
    c.send(encode(2**50, 0, {"left": {"position": [0.3, 0, 0]}}))
    c.send(encode(1, 0, {"left": {"position": [0.02, 0, 0]}}))
    _drain(op, 2)
    assert op.counts.ahead == 1 and op.counts.accepted == 1 and _pos(op) == [0.02, 0, 0]
    c.close()


def test_a_hello_starts_a_session_that_only_its_client_can_speak_in(op):
    from telescale.live.clients import MasterHands

    hands = MasterHands(*op.address)
    for _ in range(200):
        hands.send()
        op.poll()
        if hands.session:
            break
        time.sleep(0.005)
    assert hands.session and hands.session == op.session and op.counts.hellos == 1
    hands.hands["left"] = [0.05, 0.0, 0.0]
    hands.send()
    other = _Client(op)
    other.send(encode(999, 0, {"left": {"position": [0.4, 0, 0]}}, session=op.session))
    other.send(encode(999, 0, {"left": {"position": [0.4, 0, 0]}}))
    other.send(encode_hello("abcdefgh"))  # a new hello: a new session for that client
    time.sleep(0.05)
    for _ in range(20):
        op.poll()
    # the other sender's packets and hello never reach the session (the kernel drops them
    # unread once the socket is connected to the client) and never move the slave
    assert op.counts.hellos == 1 and op.session == hands.session and _pos(op) == [0.05, 0, 0]
    other.close()


def test_with_a_key_only_signed_packets_of_the_session_move_the_slave():
    key = b"0123456789abcdef-shared"
    op = NetworkOperator(port=0, key=key)
    try:
        c = _Client(op)
        c.sock.setblocking(True)
        c.send(encode_hello("nonce-0001", key=key))
        _drain(op, 1)
        welcome, _ = c.sock.recvfrom(4096)
        session = parse_welcome(welcome, "nonce-0001", key)
        assert session == op.session and parse_welcome(welcome, "nonce-0001", b"x" * 16) is None
        c.send(encode(1, 0, {"left": {"position": [0.1, 0, 0]}}, session=session))  # unsigned
        c.send(encode(2, 0, {"left": {"position": [0.1, 0, 0]}}, session=session, key=b"w" * 16))
        c.send(encode(3, 0, {"left": {"position": [0.03, 0, 0]}}, session=session, key=key))
        c.send(encode_hello("nonce-0001", key=key))  # a replayed hello starts nothing new
        _drain(op, 5)
        assert op.counts.unsigned == 1 and op.counts.bad_signature == 1
        assert op.counts.accepted == 1 and _pos(op) == [0.03, 0, 0] and op.counts.hellos == 1
        c.close()
    finally:
        op.close()


def test_listening_beyond_loopback_needs_a_key():
    with pytest.raises(ConfigError, match="--key-file"):
        NetworkOperator(port=0, host="0.0.0.0")
    r = _run("run_trial.py", "--operator", "network", "--live", "--bind", "0.0.0.0")
    _one_line(r, "--key-file")
    op = NetworkOperator(port=0, host="0.0.0.0", key=b"k" * 32)
    op.close()


def test_a_dvrk_stream_is_taken_from_loopback_or_allowed_addresses_only():
    op = NetworkOperator(port=0, key=b"k" * 32, allow=("192.0.2.7",))
    try:
        data = GOOD[2]
        op._receive(data, ("127.0.0.1", 5000))
        with pytest.raises(PacketError) as e:
            op._receive(data.replace(b"3.5", b"3.6"), ("198.51.100.1", 5000))
        assert e.value.reason == "not_allowed"
        op._receive(data.replace(b"3.5", b"3.7"), ("192.0.2.7", 5000))
        assert op.counts.accepted == 2
    finally:
        op.close()


def test_after_the_clients_silence_a_new_client_may_say_hello(op, monkeypatch):
    import telescale.live.network as net

    monkeypatch.setattr(net, "SILENCE_S", 0.2)
    first, second = _Client(op), _Client(op)
    first.send(encode(1, 0, {"left": {"position": [0.01, 0, 0]}}))
    _drain(op, 1)
    second.send(encode_hello("second-client"))  # unread while the first is the sender
    time.sleep(0.05)
    op.poll()
    assert op.counts.hellos == 0
    time.sleep(0.3)  # the first goes quiet
    op.poll()  # listening to everyone again
    second.send(encode_hello("second-client"))
    _drain(op, 2)
    assert op.counts.hellos == 1
    first.close(), second.close()


def test_a_flood_is_read_a_bounded_number_of_datagrams_a_tick(op):
    from telescale.live.network import MAX_PER_TICK

    c = _Client(op)
    for _ in range(3 * MAX_PER_TICK):
        c.send(b"junk")
    time.sleep(0.05)
    op.poll()
    assert op.counts.malformed == MAX_PER_TICK
    c.close()


def test_signing_is_an_hmac_of_the_payload():
    data = sign(b"payload", b"k" * 16)
    assert verify(data, b"k" * 16) == (b"payload", True)
    with pytest.raises(PacketError, match="bad_signature"):
        verify(data, b"j" * 16)
    assert verify(b"payload", b"k" * 16) == (b"payload", False)


def test_a_running_live_trial_applies_only_valid_packets(tmp_path):
    from telescale import preset
    from telescale.live import run_paced
    from telescale.trial import TrialConfig

    cfg = TrialConfig(scaling=preset("c=0.2"), delay_s=0.25, time_limit=1.5)
    op = NetworkOperator(port=0)
    stop = threading.Event()

    def person():
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        seq = 0
        while not stop.is_set():
            seq += 1
            sock.sendto(
                encode(seq, 0, {"left": {"position": [0.001 * (seq % 7), 0, 0]}}), op.address
            )
            for bad in HOSTILE.values():
                sock.sendto(bad, op.address)
            time.sleep(0.01)
        sock.close()

    t = threading.Thread(target=person)
    t.start()
    try:
        env, outcome, stats = run_paced(cfg, op)
    finally:
        stop.set()
        t.join()
        op.close()
    assert outcome.status in ("time_limit", "incomplete")
    xs = {round(r[2], 6) for r in op.rows if r[1] == "left"}
    assert xs <= {round(0.001 * k, 6) for k in range(7)}  # only what the valid packets carried
    assert op.counts.accepted > 10 and op.counts.malformed > 10 * len(HOSTILE) // 2


# -- signals ---------------------------------------------------------------------------------------


def _interrupt(args, after: float, sig=signal.SIGINT, timeout=120):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env)  # fmt: skip
    time.sleep(after)
    p.send_signal(sig)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_a_synthetic_trial_at_the_tick_with_its_outputs(tmp_path, sig):
    out, log = tmp_path / "r.json", tmp_path / "r.npz"
    rc, _, err = _interrupt(
        [str(ROOT / "scripts" / "run_trial.py"), "--delay", "750", "--out", str(out), "--log",
         str(log), "--quiet"], after=6.0, sig=sig)  # fmt: skip
    assert rc == 130, err
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err, err
    rec = json.loads(out.read_text())
    assert rec["status"] == "interrupted" and 0 < rec["time_s"] < 300
    with np.load(log) as z:
        assert len(z["frame_t"]) > 0 and z["frame_t"][-1] <= rec["time_s"] + 0.05


def test_a_signal_ends_a_live_trial_with_its_recording(tmp_path):
    out, rec = tmp_path / "me.json", tmp_path / "me.csv"
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = str(probe.getsockname()[1])
    probe.close()
    args = [str(ROOT / "scripts" / "run_trial.py"), "--operator", "network", "--live", "--port",
            port, "--delay", "250", "--out", str(out), "--record-master", str(rec)]  # fmt: skip
    rc, _, err = _interrupt(args, after=8.0)
    assert rc == 130, err
    assert len(err.strip().splitlines()) == 1, err
    assert json.loads(out.read_text())["status"] == "interrupted"
    assert rec.read_text().startswith("t,arm,x,y,z")


@pytest.mark.slow  # a study's first records before the signal: half a minute or more
def test_a_signal_stops_a_study_with_its_records_whole(tmp_path):
    folder = tmp_path / "s"
    records = folder / "trials.jsonl"
    args = [
        str(ROOT / "scripts" / "run_study.py"),
        "--quick",
        "--out",
        str(folder),
        "--workers",
        "2",
    ]
    p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)  # fmt: skip
    deadline = time.perf_counter() + 300
    while time.perf_counter() < deadline and p.poll() is None:
        if records.exists() and records.read_bytes().count(b"\n") >= 1:
            break  # a record is written: the signal lands among running trials
        time.sleep(0.5)
    assert p.poll() is None, "the quick study ended before the signal"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "interrupted" in err, err
    lines = records.read_bytes().splitlines(keepends=True)
    assert lines and all(line.endswith(b"\n") for line in lines)
    keys = [json.loads(line)["key"] for line in lines]
    assert len(keys) == len(set(keys))
    assert all(json.loads(line)["status"] != "interrupted" for line in lines)


# -- command lines that would overwrite, half-write or accept what cannot run -----------------------


def _run(script, *args, timeout=60):
    return subprocess.run([sys.executable, str(ROOT / "scripts" / script), *args],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


def _one_line(r, words):
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1 and words in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


CSV = "t,arm,x,y,z,jaw\n0,left,0,0,0,0.6\n1,left,0.01,0,0,0.6\n"


def test_an_output_on_an_input_is_refused_even_through_a_link(tmp_path):
    src = tmp_path / "in.csv"
    src.write_text(CSV)
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    for out in (src, link):
        r = _run("run_trial.py", "--operator", "replay", "--master", str(src), "--out", str(out))
        _one_line(r, "--master")
        assert src.read_text() == CSV


def test_render_refuses_to_write_its_video_over_its_log(tmp_path):
    log = tmp_path / "log.npz"
    np.savez(log, x=np.zeros(2))
    before = log.read_bytes()
    _one_line(_run("render_trial.py", str(log), "--video", str(log)), "--video")
    assert log.read_bytes() == before


def _npz(tmp_path, name, **arrays):
    path = tmp_path / name
    np.savez(path, **arrays)
    return path


@pytest.mark.parametrize("damage", ["empty", "truncated", "crc", "config", "qpos"])
def test_render_refuses_a_damaged_log_in_one_line(tmp_path, damage):
    from telescale import preset
    from telescale.trial import TrialConfig, run_trial, save_log_atomic

    good = tmp_path / "good.npz"
    log: dict = {}
    cfg = TrialConfig(scaling=preset("c=0.2"), time_limit=0.3)
    run_trial(cfg, log=log)
    save_log_atomic(str(good), log, cfg)
    bad = tmp_path / "bad.npz"
    data = good.read_bytes()
    if damage == "empty":
        bad.write_bytes(b"")
    elif damage == "truncated":
        bad.write_bytes(data[: len(data) // 2])
    elif damage == "crc":
        b = bytearray(data)
        b[200] ^= 0xFF
        bad.write_bytes(bytes(b))
    elif damage == "config":
        with np.load(good) as z:
            np.savez(bad, **{**dict(z), "config": np.asarray("{not json")})
    else:
        with np.load(good) as z:
            np.savez(bad, **{**dict(z), "frame_qpos": np.zeros((3, 2))})
    r = _run("render_trial.py", str(bad), "--video", str(tmp_path / "v.mp4"))
    _one_line(r, str(bad.name))
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize(
    "args, words",
    [
        (["--delays", "20000"], "20000"),
        (["--out", ""], "--out"),
        (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler"),
    ],
)
def test_a_study_refuses_bad_arguments_before_it_writes_anything(tmp_path, args, words):
    folder = tmp_path / "s"
    argv = ["--participants", "2", "--out", str(folder), *args]
    t0 = time.perf_counter()
    r = _run("run_study.py", *argv, timeout=60)
    _one_line(r, words)
    assert time.perf_counter() - t0 < 15
    assert not folder.exists() or not any(folder.iterdir())


def test_a_duplicated_record_line_and_foreign_files_are_refused(tmp_path):
    from telescale.runner import load_records

    path = tmp_path / "trials.jsonl"
    line = json.dumps({"key": "p00-d0-s0", "x": 1}) + "\n"
    path.write_text(line + line)
    with pytest.raises(ConfigError, match="twice"):
        load_records(str(path))
    folder = tmp_path / "foreign"
    folder.mkdir()
    (folder / "holiday.jpg").write_bytes(b"\xff\xd8")
    r = _run("run_study.py", "--quick", "--out", str(folder))
    _one_line(r, "holiday.jpg")


def test_the_tuner_refuses_a_setting_that_makes_its_objective_infinite(tmp_path):
    _one_line(_run("tune_scaling.py", "--lam", "1e308", "--out", str(tmp_path / "t")), "lam=")


def test_every_json_written_is_strict(tmp_path):
    from telescale.io import write_json_atomic

    with pytest.raises(ValueError):
        write_json_atomic(str(tmp_path / "x.json"), {"p": math.nan})
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize(
    "record, words",
    [
        (
            {"key": "a", "scenario": "c=0.2", "delay_ms": 0, "weighted_error": 1, "time_s": 2},
            "seed",
        ),
        (
            {
                "key": "a",
                "seed": 1,
                "scenario": "c=0.2",
                "delay_ms": 0,
                "status": "completed",
                "completed": True,
                "weighted_error": "x",
                "time_s": 2,
            },
            "weighted_error",
        ),  # fmt: skip
        (
            {
                "key": "a",
                "seed": 1,
                "scenario": "c=0.2",
                "delay_ms": 0,
                "status": "completed",
                "completed": True,
                "weighted_error": math.nan,
                "time_s": 2,
            },
            "weighted_error",
        ),  # fmt: skip
    ],
)
def test_compare_gives_one_line_errors(tmp_path, record, words):
    a = tmp_path / "a.jsonl"
    a.write_text(json.dumps(record) + "\n")
    _one_line(_run("compare_trials.py", str(a), str(a)), words)


@pytest.mark.parametrize(
    "args, words",
    [
        (["--rate", "200"], "rate"),
        (["--rate", "500"], "rate"),
        (["--max-tip-speed", "1e300"], "max_tip_speed"),
        (["--max-jaw-speed", "1e300"], "max_jaw_speed"),
    ],
)
def test_a_trial_refuses_settings_it_cannot_run(args, words):
    _one_line(_run("run_trial.py", *args, "--time-limit", "1"), words)


@pytest.mark.parametrize(
    "row, words", [("0,left,1e308,0,0,0.6", "1e+308"), ("0,left,0,0,0,1e300", "jaw")]
)
def test_a_replay_csv_with_impossible_values_is_refused_on_load(tmp_path, row, words):
    path = tmp_path / "m.csv"
    path.write_text("t,arm,x,y,z,jaw\n" + row + "\n1,left,0,0,0,0.6\n")
    _one_line(_run("run_trial.py", "--operator", "replay", "--master", str(path)), words)
