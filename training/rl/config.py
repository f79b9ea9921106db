"""Locked configs: frozen dataclasses with defaults in code, overridden from YAML.

A mistyped key is an error, never silently ignored (STYLE.md: configs are locked). So is a value
of the wrong type or a NaN/Inf number: YAML reads `.nan` and `.inf` as floats, and a NaN budget
or clip range would otherwise train silently into garbage. Every such error is a `ConfigError`
whose message names the key, the value and what is allowed; the CLIs print it as one line.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A user-supplied setting is wrong (key, type or range): printed as one line by the CLIs.

    A ValueError, so library callers that catch ValueError keep working.
    """


def from_dict(cls: type[T], data: dict[str, Any] | None, where: str = "") -> T:
    """Build dataclass `cls` from a nested dict; unknown keys, wrong types, NaN/Inf: errors."""
    if data is not None and not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a mapping, got {data!r}")
    data = dict(data or {})
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls} is not a dataclass")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(fields)
    if unknown:
        raise ConfigError(
            f"unknown config key(s) {sorted(unknown)} in {where or cls.__name__}; "
            f"known: {sorted(fields)}"
        )
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in data.items():
        key = f"{where}.{name}" if where else name
        hint = hints[name]
        sub = _dataclass_in(hint)
        if sub is not None and isinstance(value, dict):
            kwargs[name] = from_dict(sub, value, key)
        else:
            kwargs[name] = _checked(key, value, hint)
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # a __post_init__ check of the dataclass itself
        raise ConfigError(f"{where or cls.__name__}: {exc}") from exc


_PLAIN = (bool, int, float, str, list, tuple, dict, type(None))


def _checked(key: str, value: Any, hint: Any) -> Any:
    """`value` converted to `hint` (list -> tuple, int -> float), or ConfigError.

    Only plain YAML values are checked: code may pass richer objects (a FrictionSchedule for
    `env.friction` in the evaluation) that no YAML file can contain.
    """
    if not isinstance(value, _PLAIN):
        return value
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if isinstance(hint, types.UnionType) or origin is typing.Union:
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _checked(key, value, arg)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{key}={value!r}: {errors}")
    if dataclasses.is_dataclass(hint):
        raise ConfigError(f"{key}={value!r}: expected a mapping of {hint.__name__} keys")
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}={value!r}: expected a list")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_checked(f"{key}[{i}]", v, args[0]) for i, v in enumerate(value))
        if args and len(value) != len(args):
            raise ConfigError(f"{key}={value!r}: expected a list of {len(args)} values")
        return tuple(_checked(f"{key}[{i}]", v, a) for i, (v, a) in enumerate(zip(value, args)))
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}={value!r}: expected true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}={value!r}: expected an integer")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}={value!r}: expected a number")
        if not math.isfinite(value):
            raise ConfigError(f"{key}={value!r}: expected a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f'{key}={value!r}: expected a string (quote numbers: "0.1")')
        return value
    return tuple(value) if isinstance(value, list) else value


def check_range(key: str, value: float, low: float, high: float = math.inf,
                low_open: bool = True) -> None:  # fmt: skip
    """ConfigError unless low < value <= high (low <= value with `low_open=False`)."""
    ok = (value > low if low_open else value >= low) and value <= high
    if not ok:
        if math.isinf(high):
            allowed = f"{'>' if low_open else '>='} {low:g}"
        else:
            allowed = f"in {'(' if low_open else '['}{low:g}, {high:g}]"
        raise ConfigError(f"{key}={value!r}: expected a value {allowed}")


def positive_int(text: str) -> int:
    """Type for argparse: an integer > 0."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer > 0")
    return value


def non_negative_int(text: str) -> int:
    """Type for argparse: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 0")
    return value


def positive_float(text: str) -> float:
    """Type for argparse: a finite number > 0 (argparse's float accepts "nan" and "-5")."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: expected a finite number > 0")
    return value


def run_cli(main: Callable[[], Any], prog: str, errors: tuple[type[Exception], ...] = ()) -> None:
    """Run a CLI's `main()`; a user error becomes one line `prog: error: ...` and exit 2.

    User errors: ConfigError, the checkpoint/policy loaders' errors and any in `errors`; a bug
    elsewhere still shows its traceback.
    """
    from rl2_controller.checkpoint import CheckpointError
    from rl2_controller.policy import PolicyLoadError

    try:
        main()
    except (ConfigError, CheckpointError, PolicyLoadError, *errors) as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)


def one_line(exc: BaseException) -> str:
    """The message of `exc` on one line (YAML errors span several)."""
    return " ".join(str(exc).split())


def _dataclass_in(hint: Any) -> type | None:
    if dataclasses.is_dataclass(hint):
        return hint
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        for arg in typing.get_args(hint):
            if dataclasses.is_dataclass(arg):
                return arg
    return None


def to_dict(obj: Any) -> dict[str, Any]:
    """Plain nested dict (tuples as lists) for YAML/JSON dumps."""

    def conv(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (tuple, list)):
            return [conv(x) for x in v]
        return v

    return conv(obj)


def load_yaml(path: str | Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except OSError as exc:
        raise ConfigError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"malformed YAML in {path}: {one_line(exc)}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must contain a mapping at top level, got {data!r}")
    return data
