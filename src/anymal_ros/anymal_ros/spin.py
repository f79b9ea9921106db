"""The main loop of every node: executor, spinning, signals, stats at exit.

Everything on the 200 Hz path is measured to be cheap: the nodes spin rclpy's C++
EventsExecutor with `spin_once` (a Python loop, so SIGINT/SIGTERM end it cleanly) because the
Python SingleThreadedExecutor costs ~0.5 ms per message round trip on the 2-core target machine
(docs/ROS.md, "Executor").
"""

from __future__ import annotations

import gc
import json
import os
import resource
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from anymal_ros.params import EXIT_STARTUP_ERROR, StartupError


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
            flush_publishers(node, timeout_s=3.0)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def flush_publishers(node: Node, timeout_s: float = 1.0) -> bool:
    """Wait until every reliable subscriber has acknowledged what this node published.

    A reliable sample still in flight when its writer is deleted is lost: a recorder that was
    busy (a CI run under load, a fuzzer flooding the graph) then misses the node's last
    message, and the bag's integrity line reports it missing. Best-effort publishers return
    at once. Returns False (and logs a warning) when `timeout_s` passed first.
    """
    deadline = time.monotonic() + timeout_s
    unacked = []
    for pub in list(node.publishers):
        left = max(0.0, deadline - time.monotonic())
        try:
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                unacked.append(pub.topic_name)
        except Exception:  # noqa: BLE001 - a publisher destroyed early, an rmw without support
            continue
    if unacked:
        node.get_logger().warning(
            f"exit: {len(unacked)} publisher(s) not acknowledged within {timeout_s:g} s: "
            + ", ".join(sorted(unacked))
        )
    return not unacked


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
