"""Helpers shared by the scripts: argument types and the one-line error exit."""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from typing import NoReturn

__all__ = [
    "Parser",
    "add_trial_arguments",
    "check_outputs",
    "fail",
    "nonneg_float",
    "add_master_arguments",
    "check_master_arguments",
    "nonneg_int",
    "port_arg",
    "positive_float",
    "positive_int",
    "trial_config_from_args",
]


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on one line to stderr and exit with status 2."""
    print(f"error: {message.splitlines()[0] if message else 'failed'}", file=sys.stderr)
    raise SystemExit(2)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def nonneg_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    value = _number(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def nonneg_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    value = _integer(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer > 0."""
    value = _integer(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def port_arg(text: str) -> int:
    """argparse type: a UDP port, 1..65535."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} must be a port in 1..65535")
    return port


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        fail(f"{self.prog}: {message}")


# -- master clients (scripts/master_*.py) ---------------------------------------------------------


def master_key(args: argparse.Namespace) -> bytes | None:
    """The shared key a master client signs with (``--key-file``), or None."""
    from telescale.live.network import read_key

    return read_key(args.key_file) if args.key_file else None


def add_master_arguments(p: argparse.ArgumentParser) -> None:
    """A master client's flags: where the live trial listens, how often to send, how fast the
    hand moves."""
    from telescale.live.network import DEFAULT_PORT

    p.add_argument("--host", default="127.0.0.1", help="where the trial listens (127.0.0.1)")
    p.add_argument(
        "--port", type=port_arg, default=DEFAULT_PORT, help=f"its UDP port ({DEFAULT_PORT})"
    )
    p.add_argument("--rate", type=positive_float, default=200.0, help="packets per second (200)")
    p.add_argument("--speed", type=positive_float, default=0.05, help="hand speed in m/s (0.05)")
    p.add_argument(
        "--key-file",
        default=None,
        metavar="FILE",
        help="the trial's shared key: sign every packet (needed by a trial bound beyond loopback)",
    )


def check_master_arguments(args: argparse.Namespace) -> None:
    """The one-line error for a packet rate a client cannot keep."""
    if args.rate > 1000:
        fail(f"--rate={args.rate:g} is invalid: at most 1000 packets per second")
    from telescale.errors import ConfigError

    try:
        args.key = master_key(args)
    except ConfigError as e:
        fail(str(e))


# -- trial flags, shared by scripts/run_trial.py and the study --------------------------------------

# A mode's flags are its parameters (telescale.scaling.mode_params), velocity's upper bound under
# the same --max-scale as positional's; the peg tops have no flag.
_PARAM_FLAG = {"vel_max_scale": "max_scale", "peg_tops": None}


def mode_flags(mode: str) -> set[str]:
    """The mode-parameter flags (as argparse names) that ``--mode mode`` takes."""
    from telescale.scaling import mode_params

    return {_PARAM_FLAG.get(k, k) for k in mode_params(mode)} - {None}


def all_mode_flags() -> set[str]:
    """Every mode-parameter flag (as argparse names)."""
    from telescale.scaling import ALL_MODES

    return set().union(*(mode_flags(m) for m in ALL_MODES))


def add_trial_arguments(p: argparse.ArgumentParser) -> None:
    """The flags that define one trial. The mode parameters' defaults are the policies' own
    (telescale.scaling), the paper's values."""
    from telescale.presets import PRESETS
    from telescale.scaling import ConstantScaling, PositionalScaling, VelocityScaling

    c, v, pos = ConstantScaling(), VelocityScaling(), PositionalScaling()
    p.add_argument(
        "--preset",
        default=None,
        metavar="NAME",
        help=f"a named scaling instead of --mode and its parameters: {', '.join(PRESETS)}, "
        "c=X or 'velocity cap=X'",
    )
    p.add_argument(
        "--policy",
        default=None,
        metavar="SPEC",
        help="your own scaling policy instead of --mode: package.module:Name[(param=value, ...)] "
        "or a telescale.policies entry point (docs/extending.md)",
    )
    p.add_argument(
        "--mode",
        choices=("constant", "positional", "velocity"),
        default=None,
        help="scaling policy (default constant)",
    )
    p.add_argument(
        "--scale",
        type=positive_float,
        default=None,
        help=f"constant master scale for constant/positional (default {c.scale:g})",
    )
    p.add_argument(
        "--v1", type=positive_float, default=None, help=f"velocity base scale (default {v.v1:g})"
    )
    p.add_argument(
        "--v2",
        type=nonneg_float,
        default=None,
        help=f"velocity bonus rate (default {v.v2:g}, the paper's), per unit of --velocity-unit",
    )
    p.add_argument(
        "--velocity-unit",
        choices=("per-ms", "si"),
        default=None,
        help="the Eq. 5 speed ||mdot||: master displacement per 1 ms sample (per-ms, default: "
        "v2 = 100 is 0.1 s/m) or metres per second (si: the paper's v2 read literally)",
    )
    p.add_argument(
        "--k", type=positive_float, default=None, help=f"positional rate in 1/m (default {pos.k:g})"
    )
    p.add_argument(
        "--min-scale",
        type=positive_float,
        default=None,
        help=f"positional lower bound of scale_s (default {pos.min_scale:g})",
    )
    p.add_argument(
        "--max-scale",
        type=positive_float,
        default=None,
        help=f"upper bound: positional scale_s (default {pos.max_scale:g}) or velocity scale_m "
        "(default none)",
    )
    p.add_argument(
        "--delay",
        type=nonneg_float,
        default=0.0,
        metavar="MS",
        help="round-trip delay in milliseconds (default 0)",
    )
    p.add_argument(
        "--rate",
        type=positive_float,
        default=1000.0,
        metavar="HZ",
        help="control and physics rate in Hz (default 1000)",
    )
    p.add_argument("--seed", type=nonneg_int, default=0, help="trial seed (operator noise)")
    p.add_argument(
        "--participant-seed",
        type=nonneg_int,
        default=None,
        help="draw a synthetic participant from the population (default: its typical one)",
    )
    p.add_argument(
        "--operator",
        choices=("synthetic", "replay", "network"),
        default="synthetic",
        help="who drives the masters: the synthetic surgeon, a recording, or a person over UDP "
        "(network, with --live)",
    )
    p.add_argument(
        "--master", default=None, metavar="FILE", help="master trajectory CSV for --operator replay"
    )
    p.add_argument(
        "--direction",
        choices=("left-to-right", "right-to-left"),
        default="left-to-right",
        help="the rings start on the left pegs and the left arm hands each to the right "
        "(left-to-right, default), or the mirror task",
    )
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=300.0,
        metavar="S",
        help="simulated seconds before the trial stops (default 300)",
    )
    p.add_argument(
        "--max-tip-speed",
        type=positive_float,
        default=0.25,
        metavar="M_S",
        help="slave safety limit on the commanded tip speed [m/s] (0.25)",
    )
    p.add_argument(
        "--max-jaw-speed",
        type=positive_float,
        default=8.0,
        metavar="RAD_S",
        help="slave safety limit on the commanded jaw speed [rad/s] (8)",
    )
    p.add_argument(
        "--display",
        choices=("delayed", "predictive"),
        default="delayed",
        help="the operator's screen: the delayed camera feed, or with a ghost of each tool where "
        "the commands sent so far will put it (predictive)",
    )
    add_network_arguments(p)


def add_network_arguments(p: argparse.ArgumentParser) -> None:
    """--jitter, --jitter-corr, --loss, --burst: the imperfect network of a trial or a study."""
    net = p.add_argument_group(
        "network (both directions; see telescale.channel)",
        "Jitter reorders packets; lost commands leave the slave holding the last one it applied, "
        "lost frames leave the operator the last image.",
    )
    net.add_argument(
        "--jitter",
        type=nonneg_float,
        default=0.0,
        metavar="MS",
        help="standard deviation of each packet's one-way delay in ms, clipped to 3 SD (0; the "
        "paper's satellite link, 560.7 +- 16.5 ms round trip: 11.7 each way)",
    )
    net.add_argument(
        "--jitter-corr",
        type=nonneg_float,
        default=0.0,
        metavar="S",
        help="correlation time of the jitter in seconds (0: independent per packet, the most "
        "reordering)",
    )
    net.add_argument(
        "--loss",
        type=nonneg_float,
        default=0.0,
        metavar="P",
        help="long-run fraction of packets lost, 0 to 0.5 (0)",
    )
    net.add_argument(
        "--burst",
        type=nonneg_float,
        default=0.0,
        metavar="S",
        help="mean length of a loss burst in seconds (Gilbert-Elliott; 0: independent losses)",
    )


def channel_from_args(args: argparse.Namespace):
    """The ChannelModel the network flags ask for; ConfigError naming a bad value."""
    from telescale.channel import BOUNDS, ChannelModel
    from telescale.delay import ms_to_s
    from telescale.errors import ConfigError

    for flag, value, name, per, unit in (
        ("--jitter", args.jitter, "jitter_s", 1000.0, " ms"),
        ("--loss", args.loss, "loss", 1.0, ""),
        ("--burst", args.burst, "burst_s", 1.0, " s"),
        ("--jitter-corr", args.jitter_corr, "jitter_corr_s", 1.0, " s"),
    ):
        hi = BOUNDS[name] * per  # the model's bound, in the flag's unit
        if value > hi:
            raise ConfigError(f"{flag} {value:g} is invalid: expected 0 to {hi:g}{unit}")
    if args.burst > 0 and args.loss == 0:
        raise ConfigError(f"--burst {args.burst:g} needs --loss P > 0: bursts are of lost packets")
    if args.jitter_corr > 0 and args.jitter == 0:
        raise ConfigError(f"--jitter-corr {args.jitter_corr:g} needs --jitter MS > 0")
    return ChannelModel(
        jitter_s=ms_to_s(args.jitter),
        loss=args.loss,
        burst_s=args.burst,
        jitter_corr_s=args.jitter_corr,
    )


def trial_config_from_args(args: argparse.Namespace):
    """Build and validate a TrialConfig from parsed flags; ConfigError on any mismatch."""
    from telescale.delay import ms_to_s
    from telescale.errors import ConfigError
    from telescale.presets import preset
    from telescale.safety import SafetyLimits
    from telescale.scaling import Scaling
    from telescale.trial import TrialConfig

    given = {name for name in all_mode_flags() if getattr(args, name) is not None}
    if args.policy is not None and (args.preset is not None or args.mode is not None or given):
        flags = ["--preset"] * (args.preset is not None) + ["--mode"] * (args.mode is not None)
        flags += ["--" + w.replace("_", "-") for w in sorted(given)]
        raise ConfigError(
            f"--policy {args.policy!r} names the whole scaling: drop {', '.join(flags)}"
        )
    if args.preset is not None and (args.mode is not None or given):
        flags = ["--mode"] * (args.mode is not None) + [
            "--" + w.replace("_", "-") for w in sorted(given)
        ]
        raise ConfigError(
            f"--preset {args.preset!r} names the whole scaling: drop {', '.join(flags)}"
        )
    mode = args.mode or "constant"
    wrong = sorted(given - mode_flags(mode))
    if wrong:
        flags = ", ".join("--" + w.replace("_", "-") for w in wrong)
        allowed = ", ".join("--" + w.replace("_", "-") for w in sorted(mode_flags(mode)))
        raise ConfigError(f"{flags} does not apply to --mode {mode}: it takes {allowed}")
    if args.operator == "replay" and not args.master:
        raise ConfigError("--operator replay needs --master FILE (a CSV of t, arm, x, y, z, jaw)")
    if args.operator != "replay" and args.master:
        raise ConfigError("--master applies to --operator replay only")
    if args.display == "predictive" and args.operator == "network":
        raise ConfigError(
            "--display predictive is not drawn in the live window yet: use it with --operator "
            "synthetic or replay (the video shows the ghosts)"
        )
    if args.operator != "synthetic" and args.participant_seed is not None:
        raise ConfigError("--participant-seed applies to --operator synthetic only")
    if args.policy is not None:
        from telescale.presets import policy_scaling

        scaling = policy_scaling(args.policy)
    elif args.preset is not None:
        scaling = preset(args.preset)
    else:
        kw = {name: getattr(args, name) for name in ("scale", "v1", "v2", "k", "min_scale")}
        if args.velocity_unit is not None:
            kw["velocity_unit"] = args.velocity_unit.replace("-", "_")
        if args.max_scale is not None:
            kw["vel_max_scale" if mode == "velocity" else "max_scale"] = args.max_scale
        scaling = Scaling.from_params(mode, **{k: v for k, v in kw.items() if v is not None})
    channel = channel_from_args(args)
    if args.master:
        from telescale.operator import load_master_csv

        load_master_csv(args.master)  # fail now, not after building the world
    return TrialConfig(
        scaling=scaling,
        delay_s=ms_to_s(args.delay),
        rate_hz=args.rate,
        seed=args.seed,
        participant_seed=args.participant_seed,
        operator=args.operator,
        master_file=args.master,
        direction=args.direction,
        time_limit=args.time_limit,
        safety=SafetyLimits(max_tip_speed=args.max_tip_speed, max_jaw_speed=args.max_jaw_speed),
        channel=channel,
        display=args.display,
    )


def check_outputs(inputs: dict[str, str | None] | None = None, **paths: str | None) -> None:
    """Check every output path a script was given (flag name -> path, None: not given) before
    any simulation: a folder, a path under a file, an unwritable place, two outputs on one
    file, or an output on one of the ``inputs`` (flag -> path; the same file through a link too)
    raise ConfigError naming the flag. ``out_dir`` style names (ending in ``_dir``) must be
    folders."""
    from telescale.errors import ConfigError
    from telescale.io import check_output_dir, check_output_file

    read = {
        os.path.realpath(p): flag for flag, p in (inputs or {}).items() if p and os.path.exists(p)
    }
    seen: dict[str, str] = {}
    for name, path in paths.items():
        if path is None:
            continue
        folder = name.endswith("_dir")
        flag = "--" + name.removesuffix("_dir").replace("_", "-")
        full = os.path.realpath(path)
        if full in read:
            raise ConfigError(
                f"{flag} {path!r} is the input {read[full]}: an output never overwrites an "
                "input; give another path"
            )
        (check_output_dir if folder else check_output_file)(flag, path)
        if full in seen:
            raise ConfigError(
                f"{seen[full]} and {flag} name the same file {path!r}: give two paths"
            )
        seen[full] = flag


def size_arg(text: str) -> tuple[int, int]:
    """argparse type: WIDTHxHEIGHT in pixels."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT (e.g. 1280x720)") from None
    if not (64 <= w <= 3840 and 48 <= h <= 2160):
        raise argparse.ArgumentTypeError(f"{text!r} must be between 64x48 and 3840x2160")
    return w, h


def add_video_arguments(p: argparse.ArgumentParser) -> None:
    """Flags for rendering a trial to video."""
    p.add_argument(
        "--view",
        choices=("operator", "truth", "stereo", "split"),
        default="operator",
        help="operator: the endoscope d/2 late; truth: live; stereo: both eyes; split: operator | truth",
    )
    p.add_argument(
        "--size", type=size_arg, default=(1280, 720), metavar="WxH", help="frame size (1280x720)"
    )
    p.add_argument(
        "--antialias", action="store_true", help="4x multisampling (about half the speed)"
    )


def trial_bar():
    """A tqdm bar over finished trials (hidden off a terminal) and the ``progress(done, total,
    record)`` callback of ``run_study`` / ``run_pool`` that feeds it."""
    from tqdm import tqdm

    bar = tqdm(total=None, unit="trial", disable=not sys.stderr.isatty())

    def update(done: int, total: int, rec: dict) -> None:
        bar.total, bar.n = total, done
        bar.set_postfix_str(f"{rec['key']} {rec['scenario']} err {rec['weighted_error']}")
        bar.refresh()

    return bar, update


# -- flags from a config dataclass ------------------------------------------------------------------


def field_help(cls) -> dict[str, str]:
    """A dataclass's field descriptions, from the ``Attributes:`` section of its docstring
    (Google style): name -> the first sentence of its text."""
    import re

    doc = cls.__doc__ or ""
    out: dict[str, str] = {}
    if "Attributes:" not in doc:
        return out
    body = doc.split("Attributes:", 1)[1]
    name = None
    for line in body.splitlines():
        m = re.match(r"^\s{4,8}(\w+): (.*)$", line)
        if m:
            name = m.group(1)
            out[name] = m.group(2).strip().replace("``", "")
        elif name and line.strip():
            out[name] += " " + line.strip().replace("``", "")
        elif not line.strip() and name:
            name = None
    return {k: v.split(". ")[0].rstrip(".") for k, v in out.items()}


def add_config_flags(
    p: argparse.ArgumentParser,
    cls,
    *,
    flags: dict[str, str] | None = None,
    types: dict[str, Callable[[str], object]] | None = None,
    extra: dict[str, dict] | None = None,
    skip: tuple[str, ...] = (),
) -> None:
    """One flag per field of the dataclass ``cls``, its default the field's and its help the
    docstring's: ``--field-name`` (or ``flags[name]``), parsed by ``types[name]`` (default: the
    field's int, float or str; ``int | None`` fields default to None), with argparse keywords
    from ``extra[name]``. The values land under the field's name (:func:`config_from_args`)."""
    import dataclasses

    helps = field_help(cls)
    for f in dataclasses.fields(cls):
        if f.name in skip or not f.init:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        kind = (types or {}).get(f.name)
        if kind is None:
            kind = {int: nonneg_int, float: nonneg_float}.get(type(default), str)
            if default is None:
                kind = nonneg_int
        kw = {"type": kind, "default": default, "dest": f.name}
        kw.update((extra or {}).get(f.name, {}))
        text = helps.get(f.name, f.name.replace("_", " "))
        kw.setdefault("help", f"{text} ({default})" if default is not None else text)
        p.add_argument((flags or {}).get(f.name, "--" + f.name.replace("_", "-")), **kw)


def config_from_args(cls, args: argparse.Namespace, **override):
    """``cls(**fields)`` with every init field read from ``args`` (as :func:`add_config_flags`
    put them), then ``override``: no flag is copied into a field by hand."""
    import dataclasses

    kw = {
        f.name: getattr(args, f.name)
        for f in dataclasses.fields(cls)
        if f.init and hasattr(args, f.name)
    }
    return cls(**{**kw, **override})
