"""Where the controller's tick goes: CPU time of each piece of work, in-process, no graph.

Builds the real `Rl2ControllerNode` (shipped policy) and times each step of a tick on
serialized messages, best of 5 x N calls of CPU time (process_time, so preemption by other
processes does not count). `--profile` instead feeds 4 x N state/odometry pairs through the
node's callbacks under cProfile. docs/DECISIONS.md R21 has the numbers this gave.

    python benchmarks/controller_tick_profile.py [--calls 5000] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time
from collections.abc import Callable

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from anymal_ros.cdr import JointStateView
from anymal_ros.input_validation import check_vector
from anymal_ros.stamps import set_stamp
from anymal_sim import constants, lockstep


def messages(step: int, rng: np.random.Generator) -> tuple[bytes, bytes]:
    """Serialized joint state and odometry of physics step `step`."""
    ns = lockstep.step_stamp_ns(step)
    q = constants.DEFAULT_JOINT_POS_RAD + 0.05 * rng.standard_normal(12)
    js = JointState(name=list(constants.JOINT_NAMES), position=q, velocity=rng.standard_normal(12))
    js.effort = np.zeros(12)
    set_stamp(js.header.stamp, ns)
    odom = Odometry(child_frame_id="base")
    odom.header.frame_id = "odom"
    set_stamp(odom.header.stamp, ns)
    odom.pose.pose.orientation.w = 1.0
    return bytes(serialize_message(js)), bytes(serialize_message(odom))


def cpu_us(fn: Callable[[], object], calls: int) -> float:
    """Best of 5 runs of `calls` calls, CPU microseconds per call."""
    fn()
    best = float("inf")
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(calls):
            fn()
        best = min(best, (time.process_time() - t0) / calls)
    return best * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--profile", action="store_true")
    a = parser.parse_args()
    rclpy.init(args=[])
    from rl2_controller.deployment import projected_gravity
    from rl2_controller.node import Rl2ControllerNode
    from rl2_controller.observation import build_observation

    node = Rl2ControllerNode()
    rng = np.random.default_rng(0)
    if a.profile:
        data = [messages(k, rng) for k in range(4 * a.calls)]
        profile = cProfile.Profile()
        profile.enable()
        for js, odom in data:
            node._on_state(js)
            node._on_odom(odom)
        profile.disable()
        pstats.Stats(profile).sort_stats("tottime").print_stats(20)
        return
    js, odom = messages(0, rng)
    view = JointStateView(js, node._known_names)
    v, w, quat = node._parse_odom(odom)
    g, cmd, last = projected_gravity(quat), node.cmd.at(0), np.zeros(12)
    q, qd = view.position, view.velocity
    obs = build_observation(v[None], w[None], g, cmd[None], q[None], qd[None], last[None])[0]
    action = np.asarray(node.policy.act(obs), dtype=np.float64)
    parts: dict[str, Callable[[], object]] = {
        "JointStateView (cdr)": lambda: JointStateView(js, node._known_names),
        "joint state checks": lambda: (
            check_vector(view.position, 12, 10.0, "q"),
            check_vector(view.velocity, 12, 100.0, "qd"),
        ),
        "odometry parse + checks": lambda: node._parse_odom(odom),
        "projected gravity": lambda: projected_gravity(quat),
        "command at the tick": lambda: node.cmd.at(0),
        "observation": lambda: build_observation(
            v[None], w[None], g, cmd[None], q[None], qd[None], last[None]
        ),
        "policy": lambda: node.policy.act(obs),
        "finite + clip + targets": lambda: (
            np.all(np.isfinite(action)),
            constants.joint_targets_from_action(np.clip(action, -100.0, 100.0)),
        ),
        "publish targets (raw)": lambda: node._publish(0, constants.DEFAULT_JOINT_POS_RAD),
    }
    total = 0.0
    for name, fn in parts.items():
        us = cpu_us(fn, a.calls)
        total += us
        print(f"{name:28s} {us:7.1f} us")
    print(f"{'sum':28s} {total:7.1f} us")
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
