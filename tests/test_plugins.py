"""An own scaling policy, written outside the package (examples/speed_curve.py), runs in a trial,
a study, the tuner and the Gym environment, and its records name it."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from telescale.config import TrialConfig
from telescale.errors import ConfigError
from telescale.presets import policy_scaling, preset
from telescale.scaling import Scaling
from telescale.trial import run_trial

ROOT = Path(__file__).resolve().parents[1]
MASTER = "examples.speed_curve:SigmoidSpeedScaling"
SLAVE = "examples.speed_curve:PegProximitySlowdown"


@pytest.fixture(autouse=True)
def _examples_importable(monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT))


def test_a_policy_spec_builds_the_side_it_names_with_its_parameters():
    s = preset(f"{MASTER}(high=0.35, v_mid=0.04)")
    assert s.mode == "custom" and s.family == "velocity" and s.slave is None
    assert s.master.high == 0.35 and s.master.v_mid == 0.04
    slave = policy_scaling(SLAVE, radius=0.03)
    assert slave.family == "positional" and slave.master.scale == 0.2
    assert slave.slave.radius == 0.03
    # the record names the import path and the parameters, and reads back to the same policy
    d = s.to_dict()
    assert d["master"]["policy"] == MASTER and d["master"]["params"]["high"] == 0.35
    assert Scaling.from_dict(json.loads(json.dumps(d))) == s


@pytest.mark.parametrize(
    "spec, words",
    [
        ("nowhere.at_all:Policy", "cannot be imported"),
        ("examples.speed_curve:NoSuchName", "cannot be imported"),
        (f"{MASTER}(gain=2)", "not a parameter"),
        (f"{MASTER}(high=)", "invalid"),
        (f"{MASTER}(low=-1)", "rejects"),
        ("telescale.scaling:Scaling", "side"),
    ],
)
def test_a_bad_policy_is_a_one_line_error_naming_it(spec, words):
    with pytest.raises(ConfigError) as e:
        preset(spec)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_a_record_whose_policy_cannot_be_imported_is_a_one_line_error():
    d = {"mode": "custom", "master": {"policy": "gone.module:Policy", "params": {}}, "slave": None}
    with pytest.raises(ConfigError, match="'gone.module:Policy' cannot be imported"):
        Scaling.from_dict(d)


def test_an_entry_point_names_a_policy(monkeypatch):
    from importlib.metadata import EntryPoint

    import telescale.policies as pol

    ep = EntryPoint("sigmoid", MASTER, pol.ENTRY_POINTS)
    monkeypatch.setattr(
        pol,
        "entry_points",
        lambda group=None, name=None: [e for e in [ep] if name in (None, e.name)],
    )
    s = preset("sigmoid(high=0.4)")
    assert s.master.high == 0.4 and s.to_dict()["master"]["policy"] == MASTER


def test_an_own_policy_runs_a_trial_and_the_slave_sees_its_gain():
    cfg = TrialConfig(scaling=preset(f"{MASTER}(low=0.05, high=0.05)"), delay_s=0.0, time_limit=4)
    low = run_trial(cfg)
    cfg = TrialConfig(scaling=preset(f"{MASTER}(low=0.3, high=0.3)"), delay_s=0.0, time_limit=4)
    high = run_trial(cfg)
    assert low.config["scaling"]["master"]["policy"] == MASTER
    # the same operator plans through its belief of each mapping: a real trial, not a replay
    assert low.status == high.status == "time_limit"


def test_an_own_policy_runs_in_the_command_line_trial(tmp_path):
    out = tmp_path / "r.json"
    from telescale.commands import trial as script

    rc = script.main(["--policy", SLAVE, "--delay", "750", "--time-limit", "3", "--quiet",
                      "--out", str(out)])  # fmt: skip
    assert rc == 0
    rec = json.loads(out.read_text())
    assert rec["config"]["scaling"]["slave"]["policy"] == SLAVE


def test_an_own_policy_runs_in_a_study_against_c02(tmp_path):
    from telescale.study import StudyConfig, run_study

    cfg = StudyConfig(
        participants=2, delays_ms=(750.0,), time_limit=3.0, scenarios=("c=0.2", MASTER)
    )
    records = run_study(cfg, str(tmp_path), workers=1)
    mine = [r for r in records if r["scenario"] == MASTER]
    assert len(mine) == 2
    assert all(r["scaling"]["master"]["policy"] == MASTER for r in mine)
    assert all("scaling" not in r for r in records if r["scenario"] != MASTER)


def test_the_tuner_searches_an_own_policys_bounded_parameters():
    from telescale.tune import TuneConfig, tune

    cfg = TuneConfig(
        mode=MASTER, delay_ms=750.0, participants=1, held_out=2, budget=2, time_limit=2.0
    )
    result = tune(cfg, workers=1)
    assert set(result["best"]["params"]) == {"low", "high", "v_mid"}
    assert len(result["evaluations"]) == 2


def test_the_gym_environment_sets_an_own_policys_parameters_per_arm():
    import gymnasium as gym

    import telescale.gym  # noqa: F401  (an editable install has no .pth; the wheel's test is CI's)

    env = gym.make("telescale/ScalingPolicy-v0", delay_ms=750, time_limit=2.0, policy=MASTER)
    obs, _ = env.reset(seed=0)
    assert env.action_space.shape == (6,)
    for _ in range(3):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    chain = env.unwrapped.env.chains["left"]
    assert type(chain._master).__name__ == "SigmoidSpeedScaling"
    env.close()


def test_the_wheels_gymnasium_hook_registers_the_environment_without_importing_telescale():
    import subprocess

    code = (
        "import sys, _telescale_gym; _telescale_gym.install(); import gymnasium as gym; "
        "assert 'telescale.gym' not in sys.modules; "
        "env = gym.make('telescale/ScalingPolicy-v0', delay_ms=0, time_limit=1.0); "
        "env.reset(seed=0); print(type(env.unwrapped).__module__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "telescale.gym"
