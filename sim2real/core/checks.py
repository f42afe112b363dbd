"""The one way a params dataclass checks its values: every check names the full key and the rule it broke.

Numeric checks compare with ``>``/``>=``, so NaN fails every one of them (a NaN compares false); the config
layer refuses NaN and inf before these run anyway (:func:`sim2real.experiment.config.presets.build_params`).
A check that fails raises ``error`` (ValueError unless the caller's layer has its own subclass).

    positive("algo.lr", self.lr)
    within("algo.eps_train", self.eps_train, 0.0, 1.0)
    at_least("train.episodes", self.episodes, 1)
"""

from __future__ import annotations

from collections.abc import Iterable, Sized
from enum import StrEnum
from typing import Any, TypeVar

E = TypeVar("E", bound=StrEnum)


def require(ok: bool, message: str, *, error: type[ValueError] = ValueError) -> None:
    """Raise ``error(message)`` unless ``ok``: for rules the helpers below do not cover."""
    if not ok:
        raise error(message)


def positive(key: str, value: float | None, *, optional: bool = False, error: type[ValueError] = ValueError) -> None:
    """``value > 0`` (``None`` passes when ``optional``)."""
    if optional and value is None:
        return
    require(value is not None and value > 0, f"{key} = {value} must be positive{_or_null(optional)}", error=error)


def non_negative(
    key: str, value: float | None, *, optional: bool = False, error: type[ValueError] = ValueError
) -> None:
    """``value >= 0`` (``None`` passes when ``optional``)."""
    if optional and value is None:
        return
    require(value is not None and value >= 0, f"{key} = {value} must not be negative{_or_null(optional)}", error=error)


def at_least(
    key: str, value: float | None, low: float, *, optional: bool = False, error: type[ValueError] = ValueError
) -> None:
    """``value >= low`` (``None`` passes when ``optional``)."""
    if optional and value is None:
        return
    require(
        value is not None and value >= low, f"{key} = {value} must be at least {low}{_or_null(optional)}", error=error
    )


def at_most(key: str, value: float, high: float, *, why: str = "", error: type[ValueError] = ValueError) -> None:
    """``value <= high``; ``why`` (optional) says what goes wrong above it."""
    require(value <= high, f"{key} = {value} must be at most {high:g}{f' ({why})' if why else ''}", error=error)


def within(
    key: str,
    value: float,
    low: float,
    high: float,
    *,
    open_low: bool = False,
    open_high: bool = False,
    error: type[ValueError] = ValueError,
) -> None:
    """``low <= value <= high``; ``open_low`` / ``open_high`` exclude an end."""
    above = value > low if open_low else value >= low
    below = value < high if open_high else value <= high
    interval = f"{'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
    require(bool(above and below), f"{key} = {value} must lie in {interval}", error=error)


def one_of(key: str, value: Any, choices: Iterable[Any], *, error: type[ValueError] = ValueError) -> None:
    """``value`` is one of ``choices``."""
    options = list(choices)
    require(value in options, f"{key} = {value!r} must be one of {[str(c) for c in options]}", error=error)


def as_choice(key: str, value: Any, choices: type[E], *, error: type[ValueError] = ValueError) -> E:
    """``value`` as a member of the StrEnum ``choices`` (config gives members, Python callers may give strings)."""
    try:
        return choices(value)
    except ValueError:
        raise error(f"{key} = {value!r} must be one of {[str(c) for c in choices]}") from None


def pair(
    key: str, value: Sized | None, what: str, *, optional: bool = False, error: type[ValueError] = ValueError
) -> None:
    """``value`` has exactly two entries (``what`` names them, e.g. ``"[x, y] in metres"``)."""
    if optional and value is None:
        return
    require(value is not None and len(value) == 2, f"{key} = {_listed(value)} must be {what}", error=error)


def _or_null(optional: bool) -> str:
    return " or null" if optional else ""


def _listed(value: Any) -> Any:
    return list(value) if isinstance(value, Iterable) and not isinstance(value, str) else value
