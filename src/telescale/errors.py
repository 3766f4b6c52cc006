"""Exceptions raised by telescale: one root, specific subclasses."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np


class TelescaleError(Exception):
    """Root of every error telescale raises on purpose."""


class ConfigError(TelescaleError, ValueError):
    """A configuration value or an input is outside what is allowed."""


class SimulationError(TelescaleError, RuntimeError):
    """The physics did something the testbed cannot score (divergence, bad state)."""


def require(ok: bool, name: str, value: object, allowed: str) -> None:
    """Raise ConfigError naming the parameter, the bad value and what is allowed, unless ok."""
    if not ok:
        raise ConfigError(f"{name}={value!r} is invalid: expected {allowed}")


def require_finite(name: str, value: float, allowed: str = "a finite number") -> None:
    """Raise ConfigError unless value is a finite real number."""
    ok = isinstance(value, int | float | np.floating | np.integer) and math.isfinite(value)
    require(ok, name, value, allowed)


def require_positive(name: str, value: float) -> None:
    """Raise ConfigError unless value is finite and > 0."""
    require_finite(name, value, "a finite number > 0")
    require(value > 0, name, value, "a finite number > 0")


def require_choice(name: str, value: object, choices: Iterable[object]) -> None:
    """Raise ConfigError unless value is one of choices."""
    choices = tuple(choices)
    require(value in choices, name, value, "one of " + ", ".join(map(repr, choices)))


def as_points(name: str, value: object, dim: int = 3) -> np.ndarray:
    """Return value as a finite float array of shape (N, dim), or raise ConfigError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} is invalid: expected an array of shape (N, {dim})") from None
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ConfigError(f"{name} has shape {arr.shape}: expected (N, {dim})")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ConfigError(
            f"{name}[{bad[0]}, {bad[1]}]={arr[tuple(bad)]!r} is invalid: expected finite values"
        )
    return arr


def as_vector(name: str, value: object, dim: int = 3) -> np.ndarray:
    """Return value as a finite float vector of length dim, or raise ConfigError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={value!r} is invalid: expected {dim} finite numbers") from None
    if arr.shape != (dim,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}={value!r} is invalid: expected {dim} finite numbers")
    return arr
