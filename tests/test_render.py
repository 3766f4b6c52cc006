"""Rendering tests: videos read back, the operator view's exact lag, reproducible frames."""

import numpy as np
import pytest

from telescale.render import GLUnavailable, ensure_gl

try:
    ensure_gl()
    HAVE_GL = True
except GLUnavailable as e:  # pragma: no cover - depends on the machine
    HAVE_GL, WHY = False, str(e)

pytestmark = pytest.mark.skipif(not HAVE_GL, reason="no offscreen OpenGL backend")


@pytest.fixture(scope="module")
def logged():
    from telescale.scaling import Scaling
    from telescale.trial import TrialConfig, run_trial, state_log

    cfg = TrialConfig(scaling=Scaling.from_params("velocity"), delay_s=0.75, time_limit=3.0)
    log = {}
    run_trial(cfg, log=log)
    return state_log(log, cfg)


def test_short_trial_renders_to_an_mp4_with_the_expected_frames(logged, tmp_path):
    import cv2

    from telescale.render import render_video

    path = tmp_path / "t.mp4"
    n = render_video(logged, str(path), "split", 320, 180)
    cap = cv2.VideoCapture(str(path))
    count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    w, h = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    frames = []
    ok, f = cap.read()
    while ok:
        frames.append(f)
        ok, f = cap.read()
    assert abs(count - 3.0 * 30) <= 1 and n == count == len(frames)
    assert (w, h) == (320, 180)
    assert all(float(np.std(f)) > 10 for f in frames[::10])  # not blank
    assert not list(tmp_path.glob(".tmp-*"))


def test_operator_view_lags_truth_by_exactly_h_fb_frames(logged):
    from telescale.render import TrialRenderer

    lag = logged.feedback_frames
    assert lag == 11  # round(0.75 * 30 / 2)
    with (
        TrialRenderer(logged, "operator", 320, 180, hud=False) as op,
        TrialRenderer(logged, "truth", 320, 180, hud=False) as tr,
    ):
        for k in (lag, 40, len(logged) - 1):
            np.testing.assert_array_equal(op.frame(k), tr.frame(k - lag))
        assert not np.array_equal(op.frame(60), tr.frame(60))  # the arm has moved in 11 frames


def test_rendering_a_logged_trial_twice_gives_identical_frames(logged):
    from telescale.render import TrialRenderer

    with TrialRenderer(logged, "stereo", 320, 180) as a:
        first = [a.frame(k) for k in (0, 30, 60)]
    with TrialRenderer(logged, "stereo", 320, 180) as b:
        second = [b.frame(k) for k in (0, 30, 60)]
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)


def test_npz_log_round_trips_and_renders(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    log, video = tmp_path / "l.npz", tmp_path / "v.mp4"
    r = subprocess.run(
        [
            sys.executable,
            str(root / "scripts/run_trial.py"),
            "--time-limit",
            "1",
            "--log",
            str(log),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    r = subprocess.run(
        [
            sys.executable,
            str(root / "scripts/render_trial.py"),
            str(log),
            "--video",
            str(video),
            "--size",
            "160x120",
            "--view",
            "truth",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert video.stat().st_size > 0 and "31 frames" in r.stdout
    bad = subprocess.run(
        [
            sys.executable,
            str(root / "scripts/render_trial.py"),
            str(tmp_path / "nope.npz"),
            "--video",
            str(video),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1


def test_bad_view_and_size_rejected(logged):
    from telescale.errors import ConfigError
    from telescale.render import TrialRenderer

    with pytest.raises(ConfigError, match="view"):
        TrialRenderer(logged, "sideways")
    with pytest.raises(ConfigError, match="size"):
        TrialRenderer(logged, "truth", 10, 10)
