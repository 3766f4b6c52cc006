"""Your own scaling policy, without editing telescale.

A policy is a frozen dataclass whose fields are its parameters, following one of two protocols
(the built-in :class:`~telescale.scaling.ConstantScaling`, :class:`~telescale.scaling.VelocityScaling`
and :class:`~telescale.scaling.PositionalScaling` follow them too):

- **master side** (Eq. 1's ``scale_m``, before the delay line): ``side = "master"``,
  ``speed_dependent`` (a ClassVar: whether ``scale_at`` reads the filtered hand speed),
  ``scale_at(speed) -> float`` and ``scale_at_many(speeds) -> np.ndarray`` (speeds in m/s, the
  same values element by element);
- **slave side** (Eq. 3's ``scale_s``, after the delay line): ``side = "slave"``,
  ``needs_other`` (a ClassVar: whether ``scale_at`` takes the other tool's position),
  ``max_scale`` (its gain far from every obstacle), ``scale_at(point[, other]) -> float`` and
  ``scale_at_many(points) -> np.ndarray`` (board-frame positions in m).

A field with ``metadata={"bounds": (low, high)}`` is a tunable parameter: the tuner searches it
and the Gym environment's action sets it.

A policy is named by a *policy spec*: ``package.module:Name`` or the name of an entry point in
the ``telescale.policies`` group, optionally with parameters, ``package.module:Name(gain=0.3)``
(Python literals). A master policy runs with the identity on the slave side; a slave policy
after the paper's c = 0.2 master scale (as its positional scenario does). Results record the
policy's import path and its parameters (``Scaling.to_dict``), and a record whose policy cannot
be imported is a one-line error naming it.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import math
import os
import re
import sys
from importlib.metadata import entry_points
from typing import Any

from telescale.errors import ConfigError

__all__ = [
    "ENTRY_POINTS",
    "is_policy_spec",
    "load_policy_class",
    "make_policy",
    "policy_params",
    "policy_path",
    "policy_side",
    "tunables",
]

ENTRY_POINTS = "telescale.policies"
_REF = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")
_NAME = re.compile(r"^[A-Za-z_][\w.-]*$")


def policy_path(policy: object) -> str:
    """``module:QualName`` of a policy (or its class)."""
    cls = policy if isinstance(policy, type) else type(policy)
    return f"{cls.__module__}:{cls.__qualname__}"


def _split(spec: str) -> tuple[str, str]:
    """``(reference, parameter text)`` of ``ref`` or ``ref(params)``."""
    spec = spec.strip()
    if spec.endswith(")") and "(" in spec:
        ref, _, rest = spec.partition("(")
        return ref.strip(), rest[:-1]
    return spec, ""


def is_policy_spec(text: object) -> bool:
    """Whether ``text`` names a plug-in policy (an import path, or an entry point of the
    ``telescale.policies`` group), as opposed to a preset or mode name."""
    if not isinstance(text, str):
        return False
    ref = _split(text)[0]
    if _REF.match(ref):
        return True
    return bool(_NAME.match(ref)) and any(ep.name == ref for ep in entry_points(group=ENTRY_POINTS))


def load_policy_class(ref: str) -> type:
    """The policy class a reference names: ``package.module:Name`` or an entry point name."""
    if not _REF.match(ref):
        for ep in entry_points(group=ENTRY_POINTS, name=ref):
            ref = ep.value.strip()
            break
        else:
            raise ConfigError(
                f"policy {ref!r} is invalid: expected package.module:Name or an entry point of "
                f"the {ENTRY_POINTS!r} group"
            )
    module, _, name = ref.partition(":")
    try:
        obj: Any = _import(module)
        for part in name.split("."):
            obj = getattr(obj, part)
    except Exception as e:  # the policy's own import error, in one line
        raise ConfigError(f"policy {ref!r} cannot be imported: {type(e).__name__}: {e}") from None
    if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
        raise ConfigError(f"policy {ref!r} is invalid: expected a dataclass of its parameters")
    policy_side(obj)
    return obj


def _import(module: str):
    """Import ``module``; a module not found on the path is looked for in the working directory
    too (as ``python -m`` would find it), so ``examples.x:Name`` works from a checkout."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        cwd = os.getcwd()
        if e.name != module.split(".")[0] or cwd in sys.path or "" in sys.path:
            raise
        sys.path.append(cwd)
        return importlib.import_module(module)


def _params(text: str, ref: str) -> dict[str, Any]:
    if not text.strip():
        return {}
    try:
        call = ast.parse(f"f({text})", mode="eval").body
        assert isinstance(call, ast.Call) and not call.args
        return {k.arg: ast.literal_eval(k.value) for k in call.keywords if k.arg}
    except (SyntaxError, ValueError, AssertionError):
        raise ConfigError(
            f"policy parameters {text!r} of {ref!r} are invalid: expected name=value, ... with "
            "Python literals"
        ) from None


def make_policy(spec: str, **params: Any) -> object:
    """A policy instance from a spec (``ref`` or ``ref(name=value, ...)``); ``params`` join
    (and override) the spec's own."""
    ref, text = _split(spec)
    cls = load_policy_class(ref)
    kw = {**_params(text, ref), **params}
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(kw) - names)
    if unknown:
        raise ConfigError(
            f"{unknown[0]}={kw[unknown[0]]!r} is not a parameter of policy {ref!r}: it takes "
            f"{', '.join(sorted(names)) or 'none'}"
        )
    try:
        policy = cls(**kw)
    except ConfigError:
        raise
    except (TypeError, ValueError) as e:
        raise ConfigError(f"policy {ref!r} rejects {kw}: {e}") from None
    check_policy(policy)
    return policy


def policy_side(policy: object) -> str:
    """``master`` or ``slave``: the side of the delay line a policy (or class) works on."""
    side = getattr(policy, "side", None)
    if side not in ("master", "slave"):
        raise ConfigError(
            f"policy {policy_path(policy)!r} is invalid: its 'side' must be 'master' or 'slave' "
            f"(got {side!r})"
        )
    return side


def check_policy(policy: object) -> None:
    """ConfigError unless ``policy`` follows its side's protocol (module docstring)."""
    side = policy_side(policy)
    need = ("scale_at", "scale_at_many") + (
        ("speed_dependent",) if side == "master" else ("needs_other", "max_scale")
    )
    missing = [n for n in need if not hasattr(policy, n)]
    if missing:
        raise ConfigError(
            f"policy {policy_path(policy)!r} is invalid: a {side} policy needs {', '.join(missing)}"
        )
    if not dataclasses.is_dataclass(policy) or not type(policy).__dataclass_params__.frozen:
        raise ConfigError(f"policy {policy_path(policy)!r} is invalid: expected a frozen dataclass")


def policy_params(policy: object) -> dict[str, Any]:
    """A policy's parameters as a JSON-ready dict (its init fields)."""

    def plain(v):  # tuples, nested or not (peg tops), as JSON lists
        return [plain(x) for x in v] if isinstance(v, tuple) else v

    return {f.name: plain(getattr(policy, f.name)) for f in dataclasses.fields(policy) if f.init}


def tunables(cls_or_policy: object) -> dict[str, tuple[float, float]]:
    """A policy's tunable parameters: name -> (low, high) from its fields' ``bounds``."""
    out = {}
    for f in dataclasses.fields(cls_or_policy):
        b = f.metadata.get("bounds") if f.metadata else None
        if b is not None:
            lo, hi = (float(x) for x in b)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ConfigError(
                    f"bounds {b!r} of {policy_path(cls_or_policy)}.{f.name} are invalid: "
                    "expected finite low < high"
                )
            out[f.name] = (lo, hi)
    return out
