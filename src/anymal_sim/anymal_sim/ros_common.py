"""rclpy plumbing shared by the four nodes: parameters, QoS, stamps, counters, the main loop.

Kept apart from the ROS-free cores; the health side (/diagnostics, throttled logs) is in
`ros_health.py`. Everything on the 200 Hz path here is measured to be cheap:
the nodes spin rclpy's C++ EventsExecutor with `spin_once` (a Python loop, so SIGINT/SIGTERM
end it cleanly) because the Python SingleThreadedExecutor costs ~0.5 ms per message round trip
on the 2-core target machine (docs/ROS.md, "Executor").
"""

from __future__ import annotations

import gc
import json
import os
import resource
import signal
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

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


def reliable_qos(depth: int) -> QoSProfile:
    """Reliable, volatile, keep-last `depth`: the 200 Hz lockstep topics (nothing may drop)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


def latched_qos(depth: int) -> QoSProfile:
    """Reliable, transient-local: late joiners (and the recorder) get the last `depth` values."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def steady_clock() -> Clock:
    """Wall-clock (monotonic) time for watchdogs: they must fire even when sim time stops."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def stamp_ns(stamp: Any) -> int:
    """builtin_interfaces/Time -> int nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp: Any, ns: int) -> None:
    """Write int nanoseconds into a builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)


class RawTemplate:
    """A message serialized once whose float64 fields are then patched in place.

    Publishing the bytes (`Publisher.publish(bytes)`) skips rclpy's Python-to-C conversion and
    the CDR serialization: on the 200 Hz path that halves the per-message cost. The template
    keeps every string and sequence length of `msg` (joint names, frame ids), so only values
    may change. Field offsets are found by serializing sentinel values, never hard-coded.

    Args:
        msg: the message to serialize (its strings and array lengths are kept).
        fields: name -> attribute path of a float64 array ("position") or a list of scalar
            attribute paths that lie consecutively in the CDR ("pose.pose.position.x", ...).
        stamp: the message starts with a Header (or is a Clock): expose `set_stamp`.

    """

    _STAMP = struct.Struct("<iI")

    def __init__(self, msg: Any, fields: dict[str, str | list[str]], stamp: bool = True) -> None:
        from rclpy.serialization import serialize_message

        sentinels: dict[str, list[float]] = {}
        k = 0
        for name, path in fields.items():
            n = len(_get(msg, path)) if isinstance(path, str) else len(path)
            values = [1.2345678901234567e300 * (1.0 + 1e-6 * (k + i)) for i in range(n)]
            k += n
            sentinels[name] = values
            if isinstance(path, str):
                _set(msg, path, values)
            else:
                for p, v in zip(path, values):
                    _set(msg, p, v)
        self.buffer = bytearray(serialize_message(msg))
        self.views: dict[str, np.ndarray] = {}
        for name, values in sentinels.items():
            packed = struct.pack(f"<{len(values)}d", *values)
            offset = self.buffer.find(packed)
            if offset < 0 or self.buffer.find(packed, offset + 1) >= 0:
                raise RuntimeError(f"cannot locate field {name} in the serialized template")
            view = np.frombuffer(self.buffer, dtype=np.float64, count=len(values), offset=offset)
            view[:] = 0.0
            self.views[name] = view
        self._stamped = stamp

    def set_stamp(self, ns: int) -> None:
        sec, nanosec = divmod(int(ns), 1_000_000_000)
        self._STAMP.pack_into(self.buffer, 4, sec, nanosec)

    def data(self) -> bytes:
        return bytes(self.buffer)


def _get(obj: Any, path: str) -> Any:
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def _set(obj: Any, path: str, value: Any) -> None:
    head, _, last = path.rpartition(".")
    setattr(_get(obj, head) if head else obj, last, value)


class CountedPublisher:
    """A publisher that counts what it sent (the slip test compares this with the bag)."""

    __slots__ = ("count", "publisher", "topic")

    def __init__(self, node: Node, msg_type: type, topic: str, qos: QoSProfile) -> None:
        self.publisher = node.create_publisher(msg_type, topic, qos)
        self.topic = self.publisher.topic_name
        self.count = 0

    def publish(self, msg: Any) -> None:
        """Publish a message object or its serialized bytes (see RawTemplate)."""
        self.publisher.publish(msg)
        self.count += 1


def published_counts(*publishers: CountedPublisher) -> dict[str, int]:
    return {p.topic: p.count for p in publishers}


class MatchGate:
    """Call `open_inputs` only once this node's lockstep links are matched in DDS.

    The sim starts stepping when its own readers are matched, so a node must not subscribe to
    the sim's state before its own links are up: a reliable, volatile sample written before
    its writer has matched a reader (or before the reader has matched the writer) is never
    delivered, and the tick it carried times out into a safe state. Each link is
    (description, count function, required count), e.g. a publisher's
    `get_subscription_count` (writer side) or a subscription's `get_publisher_count`.
    While a link is missing the node logs, every `warn_every_s`, which one it waits for.
    """

    def __init__(
        self,
        node: Node,
        links: list[tuple[str, Callable[[], int], int]],
        open_inputs: Callable[[], None],
        period_s: float = 0.02,
        warn_every_s: float = 10.0,
    ) -> None:
        self._node, self._open_inputs = node, open_inputs
        self._links = [link for link in links if link[2] > 0]
        self._warn_every_s = warn_every_s
        self._started = self._last_warn = time.monotonic()
        self.is_open = False
        self._timer = node.create_timer(period_s, self._poll, clock=steady_clock())
        self._poll()

    def missing(self) -> list[str]:
        return [f"{what} ({count()}/{n})" for what, count, n in self._links if count() < n]

    def _poll(self) -> None:
        if self.is_open:
            return
        missing = self.missing()
        if not missing:
            self.is_open = True
            self._timer.cancel()
            self._open_inputs()
            return
        now = time.monotonic()
        if now - self._last_warn >= self._warn_every_s:
            self._last_warn = now
            self._node.get_logger().warning(
                f"not subscribing to the state yet: waiting {now - self._started:.0f} s for "
                + ", ".join(missing)
            )


def write_stats(path: str, stats: dict[str, Any]) -> None:
    """Write a node's counters as JSON (atomic rename, so a reader never sees half a file)."""
    if not path:
        return
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_suffix(target.suffix + ".tmp")
    tmp.write_text(json.dumps(stats, indent=1, sort_keys=True, default=float))
    os.replace(tmp, target)


def make_executor(kind: str) -> Any:
    """'events' (rclpy's C++ EventsExecutor, default) or 'single' (SingleThreadedExecutor)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single":
        return SingleThreadedExecutor()
    raise StartupError(f"executor must be 'events' or 'single', got {kind!r}")


def spin_slices(executor: Any, stop: Callable[[], bool], slice_s: float = 0.1) -> None:
    """Spin in `slice_s` slices until `stop()`: events are dispatched by the executor itself.

    `spin_until_future_complete` on a future that never completes keeps the EventsExecutor in
    C++ for the whole slice (no Python between events), yet returns often enough for Ctrl-C
    and `stop` to be seen; `spin()` of the EventsExecutor would ignore SIGINT.
    """
    while not stop():
        spin_for(executor, slice_s)


_NEVER = Future()


def spin_for(executor: Any, seconds: float) -> None:
    """Dispatch events for `seconds` of wall time (in C++ for the EventsExecutor)."""
    executor.spin_until_future_complete(_NEVER, timeout_sec=seconds)


def spin_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Init rclpy, build the node, spin until Ctrl-C/SIGTERM, write stats; return exit code.

    The node may define `stats() -> dict` (written to its `stats_file` parameter at exit) and
    `executor_kind`. A StartupError (or a bad parameter) is logged as FATAL and returns
    EXIT_STARTUP_ERROR; Ctrl-C and SIGTERM are a normal, quiet exit (code 0).

    Signals only set a flag that the spin loop checks between slices: rclpy's own handler
    would raise KeyboardInterrupt inside whatever callback is running, e.g. between the
    sim's joint-state and odometry publishes of one step. A second signal aborts at once.
    """
    stop: dict[str, int | None] = {"signal": None}

    def request_stop(signum: int, _frame: object) -> None:
        if stop["signal"] is not None:
            raise KeyboardInterrupt
        stop["signal"] = signum

    try:
        rclpy.init(
            args=args if args is not None else sys.argv,
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as exc:  # malformed --ros-args (e.g. a bad -p override)
        _fatal(None, factory, f"{type(exc).__name__}: {exc}")
        return EXIT_STARTUP_ERROR
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, request_stop)
    node: Node | None = None
    code = 0
    cpu_ready = 0.0
    try:
        node = factory()
        freeze_startup_objects()
        cpu_ready = _cpu_s()
        executor = make_executor(getattr(node, "executor_kind", "events"))
        executor.add_node(node)
        spin_slices(executor, lambda: stop["signal"] is not None or not rclpy.ok())
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:
        _fatal(node, factory, str(exc))
        code = EXIT_STARTUP_ERROR
    except Exception as exc:  # parameter type errors and the like, at start-up
        if node is not None and getattr(node, "started", True):
            raise
        _fatal(node, factory, f"{type(exc).__name__}: {exc}")
        code = EXIT_STARTUP_ERROR
    finally:
        if node is not None:
            stats_fn = getattr(node, "stats", None)
            path = getattr(node, "stats_file", "")
            if stats_fn is not None and path:
                cpu = _cpu_s()
                write_stats(
                    path, {**stats_fn(), "cpu_s": cpu, "cpu_after_startup_s": cpu - cpu_ready}
                )
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def freeze_startup_objects() -> None:
    """Move everything allocated at start-up out of the garbage collector's sight.

    A node holds ~180 000 GC-tracked objects once torch, rclpy and the model are loaded; a
    full collection then takes 100-300 ms (measured: 300 ms on the loaded 2-core machine),
    a lockstep stall whenever Python decides to run one. After `gc.freeze()` collections only
    scan what was allocated since (the tick path allocates almost nothing: 4 young
    collections in 3000 ticks), so they take microseconds.
    """
    gc.collect()
    gc.freeze()


def _cpu_s() -> float:
    """User + system CPU seconds of this process (all threads, DDS ones included)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _fatal(node: Node | None, factory: Callable[[], Node], message: str) -> None:
    name = node.get_name() if node is not None else getattr(factory, "__name__", "node")
    rclpy.logging.get_logger(name).fatal(f"cannot start: {message}")
    print(f"[FATAL] {name}: cannot start: {message}", file=sys.stderr, flush=True)
