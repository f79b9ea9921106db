"""Node parameters: typed declarations, live-parameter validators and the start-up error."""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

# Exit code of a node that refuses to start (missing/corrupt/incompatible file or parameter).
EXIT_STARTUP_ERROR = 2


class StartupError(RuntimeError):
    """A node cannot start; the message says why and main() exits with EXIT_STARTUP_ERROR."""


# A live-parameter check: value -> None if acceptable, else the reason it is refused.
Validator = Callable[[Any], "str | None"]


def declare_params(
    node: Node, spec: dict[str, tuple[Any, str]], live: dict[str, Validator] | None = None
) -> SimpleNamespace:
    """Declare `name: (default, description)` parameters and return their values.

    Every parameter has a typed default, so a YAML value of the wrong type is refused by rcl
    at start-up instead of misbehaving later. Parameters named in `live` may be changed while
    the node runs: each new value is checked by its validator (a refusal carries the reason
    back to the caller of SetParameters) and, once accepted, written into the returned
    namespace, which the node reads on every use. All others are read-only: they shaped the
    node at start-up (topics, QoS, files), and changing them later would silently do nothing.
    """
    live = live or {}
    unknown = set(live) - set(spec)
    if unknown:
        raise StartupError(f"live parameters {sorted(unknown)} are not declared")
    values = {}
    for name, (default, description) in spec.items():
        descriptor = ParameterDescriptor(
            description=description + ("" if name in live else " (start-up only)"),
            read_only=name not in live,
        )
        values[name] = node.declare_parameter(name, default, descriptor).value
    for name, check in live.items():
        reason = check(values[name])
        if reason is not None:
            raise StartupError(f"parameter {name} = {values[name]!r}: {reason}")
    namespace = SimpleNamespace(**values)

    def on_set(params: list[Parameter]) -> SetParametersResult:
        for param in params:
            if param.name in live:
                reason = live[param.name](param.value)
                if reason is not None:
                    return SetParametersResult(
                        successful=False, reason=f"{param.name} = {param.value!r}: {reason}"
                    )
        for param in params:
            if param.name in live:
                setattr(namespace, param.name, param.value)
        hook = getattr(node, "on_live_parameters", None)
        if hook is not None:
            hook([p.name for p in params if p.name in live])
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return namespace


def positive(value: Any) -> str | None:
    """Validator: a number > 0."""
    return None if value > 0 else "must be > 0"


def non_negative(value: Any) -> str | None:
    """Validator: a number >= 0."""
    return None if value >= 0 else "must be >= 0"


def one_of(*choices: str) -> Validator:
    """Validator: one of `choices`."""
    return lambda value: None if value in choices else f"must be one of {list(choices)}"
