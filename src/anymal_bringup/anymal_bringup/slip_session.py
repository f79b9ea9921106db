"""One slip-test run: the four node processes, the launcher node, shutdown and the report.

`SlipRun.run()` starts the nodes, waits until every link and recorder subscription is matched,
starts the sim, plays the scenario, stops the nodes (SIGINT), finalizes the bag and returns the
result dict (status, counts, integrity, node stats, the summary recomputed from the bag).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import time
import traceback
from pathlib import Path

import rclpy
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger

from anymal_bringup import integrity
from anymal_bringup.bag_data import read_bag
from anymal_bringup.launcher import Launcher, isolation_plan
from anymal_bringup.launcher_node import LauncherNode
from anymal_bringup.recorder import BagRecorder
from anymal_bringup.scenario import Scenario
from anymal_bringup.scoring import summarize
from anymal_ros.spin import make_executor, spin_for
from anymal_sim import lockstep
from rl2_controller.node_params import resolved_topic
from terrain_manager.terrain_file import write_terrain_file

HIDDEN_STATE_TOPIC = resolved_topic("hidden_topic")  # the controller node's ~/hidden_state
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)  # each stops the run cleanly


# Node counters that mean a step or tick did not get its scheduled input in time: a lockstep run
# with any of them non-zero differs from the training env (safe steps, late schedule items).
DEVIATION_COUNTERS = {
    "anymal_sim": ("timeouts", "safe_steps", "late_friction"),
    "actuator_net": ("timeouts", "hold_steps"),
    "rl2_controller": ("timeouts", "safe_ticks", "late_cmd_vel"),
}


def lockstep_deviations(stats: dict[str, dict]) -> dict[str, int | None]:
    """`node.counter` -> count from the nodes' stats files (None: the node wrote none)."""
    out: dict[str, int | None] = {}
    for node, names in DEVIATION_COUNTERS.items():
        counters = stats.get(node, {}).get("counters")
        for name in names:
            out[f"{node}.{name}"] = None if counters is None else counters.get(name)
    return out


class SlipRun:
    """One run: processes, recorder, scenario player; `run()` returns the result dict."""

    REQUIRED_SUBSCRIBERS = {  # topic -> readers that must be matched before step 0
        "/joint_states": 3,
        "/odom": 2,
        "/joint_targets": 2,
        "/joint_torques": 2,
        "/cmd_vel": 2,
        "/friction": 2,
    }

    def __init__(self, scenario: Scenario, out_dir: Path, args: argparse.Namespace) -> None:
        self.scenario, self.out, self.a = scenario, out_dir, args
        self.bag_path = out_dir / "bag"
        self.stats_dir = out_dir / "stats"
        self.stop_requested = 0
        self.messages: list[str] = []

    def _node_overrides(self) -> dict[str, dict[str, object]]:
        a, s = self.a, self.scenario
        rough = a.terrain not in (None, "flat")
        stats = {pkg: str(self.stats_dir / f"{pkg}.json") for pkg in
                 ("terrain_manager", "actuator_net", "rl2_controller", "anymal_sim")}  # fmt: skip
        return {
            "terrain_manager": {
                "condition": s.friction, "seed": s.seed, "horizon_s": s.duration_s + 1.0,
                "stats_file": stats["terrain_manager"],
            },
            "actuator_net": {
                "model": a.actuator, "mode": a.mode, "stats_file": stats["actuator_net"],
                "min_torque_subscribers": 2,  # the sim and the recorder
            },
            "rl2_controller": {
                "policy_path": a.policy, "publish_hidden": not a.no_hidden,
                "policy_backend": a.policy_backend,
                "stats_file": stats["rl2_controller"],
                "min_target_subscribers": 2,  # the actuator and the recorder
                "min_output_subscribers": 1,  # the recorder: tick 0's GRU state is in the bag
            },
            "anymal_sim": {
                "mode": a.mode, "real_time_factor": a.rtf, "duration_s": s.duration_s,
                "autostart": False, "min_state_subscribers": 3, "min_odom_subscribers": 2,
                "min_other_subscribers": 1,
                "stats_file": stats["anymal_sim"],
                **({"terrain_file": self._terrain_file()} if rough else {}),
            },
        }  # fmt: skip

    def _terrain_file(self) -> str:
        """`--terrain KIND`: the terrain manager writes the tile, the sim loads it as data."""
        return str(write_terrain_file(self.out / "terrain.npz", self.a.terrain))

    def _log(self, text: str) -> None:
        print(f"[slip_test] {text}", flush=True)

    def _on_sigint(self, _sig: int, _frame: object) -> None:
        self.stop_requested += 1
        if self.stop_requested == 1:
            name = signal.Signals(_sig).name
            self._log(f"{name}: stopping the nodes and finalizing the bag (again to force)")

    def run(self) -> dict[str, object]:
        self.out.mkdir(parents=True, exist_ok=True)
        plan = isolation_plan() if self.a.isolate_controller else None
        if self.a.isolate_controller and plan is None:
            self._log("--isolate-controller: fewer than 2 CPUs available, nothing pinned")
        launcher = Launcher(self.out / "logs", self.a.domain_id, cpu_plan=plan)
        own_cpus = os.sched_getaffinity(0) if plan else None
        if plan:  # before rclpy.init: the recorder's DDS threads inherit it
            os.sched_setaffinity(0, plan["rest"])
            self._log(f"controller pinned to CPU {sorted(plan['controller'])}, the rest to "
                      f"{sorted(plan['rest'])}")  # fmt: skip
        previous = {sig: signal.signal(sig, self._on_sigint) for sig in STOP_SIGNALS}
        for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
            os.environ[key] = launcher.env[key]  # this process joins the children's graph
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        node = executor = None
        status = "completed"
        wall0 = time.perf_counter()
        try:
            for pkg, overrides in self._node_overrides().items():
                launcher.start(pkg, overrides)
            node = LauncherNode(self.scenario, self.bag_path)
            executor = make_executor("events")
            executor.add_node(node)
            status = self._wait_ready(node, executor, launcher)
            if status == "ready":
                status = self._play(node, executor, launcher)
        except Exception:  # noqa: BLE001 - still stop the nodes, finalize and report
            self._log(f"launcher error:\n{traceback.format_exc()}")
            status = "launcher_error"
        finally:
            codes, cmd_published = self._shut_down(launcher, node, executor)
            self.recorder_report = node.recorder.report() if node is not None else {}
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            if own_cpus:
                os.sched_setaffinity(0, own_cpus)
        wall_s = time.perf_counter() - wall0
        usage = resource.getrusage(resource.RUSAGE_SELF)
        self.launcher_cpu_s = usage.ru_utime + usage.ru_stime
        return self._report(status, codes, cmd_published, launcher, wall_s)

    def _shut_down(
        self, launcher: Launcher, node: LauncherNode | None, executor: object
    ) -> tuple[dict[str, int | None], int]:
        """Stop the nodes, drain, and always finalize the bag, whatever fails on the way."""
        codes: dict[str, int | None] = {}
        try:
            spin = (lambda t: spin_for(executor, t)) if node else None
            codes = launcher.stop(timeout_s=10.0 if self.stop_requested < 2 else 0.5, spin=spin)
            if node is not None:  # drain: what the nodes say they sent, up to 5 s
                sent = self._published_by_nodes()
                end, least = time.monotonic() + 5.0, time.monotonic() + 0.5
                while time.monotonic() < end:
                    spin_for(executor, 0.05)
                    counts = node.recorder.counts
                    done = all(counts.get(topic, 0) >= n for topic, n in sent.items())
                    if done and time.monotonic() >= least:
                        break
        finally:
            try:
                if node is not None:
                    node.recorder.close()
            finally:
                cmd_published = node.cmd_published if node is not None else 0
                if node is not None:
                    node.destroy_node()
                rclpy.try_shutdown()
                if not codes:
                    codes = {n.package: n.returncode() for n in launcher.nodes}
        return codes, cmd_published

    def _published_by_nodes(self) -> dict[str, int]:
        """Per-topic publish counts from the stats files the stopped nodes wrote at exit."""
        sent: dict[str, int] = {}
        for path in sorted(self.stats_dir.glob("*.json")):
            try:
                sent.update(json.loads(path.read_text()).get("published", {}))
            except (OSError, ValueError):
                pass
        return sent

    def _wait_ready(self, node: LauncherNode, executor: object, launcher: Launcher) -> str:
        deadline = time.monotonic() + self.a.startup_timeout
        self._log(
            f"starting 4 nodes (ROS_DOMAIN_ID={launcher.domain_id}), logs in {launcher.log_dir}"
        )
        while time.monotonic() < deadline:
            spin_for(executor, 0.1)
            if self.stop_requested:
                return "interrupted"
            if launcher.failed():
                return "node_failed"
            node.poll(foreign=False)
            if not node.start_client.service_is_ready():
                continue
            if all(node.count_subscribers(t) >= n for t, n in self.REQUIRED_SUBSCRIBERS.items()):
                rec = node.recorder
                if self._first_step_topics(rec) <= set(rec.topics) and not rec.unmatched():
                    settle = time.monotonic() + 1.0
                    while time.monotonic() < settle:
                        spin_for(executor, 0.05)
                        node.poll()
                    return "ready"
        return "startup_timeout"

    def _first_step_topics(self, rec: BagRecorder) -> set[str]:
        """Topics whose step-0 message the bag must hold: the recorder is subscribed before start.

        The controller's GRU state is published from the first tick; a subscription made after
        it (discovery is slow on a loaded machine) lost that sample. Every topic already seen
        from the project's own nodes counts too (e.g. `~/ground_estimate`). This is the reader
        side; the writers wait for the recorder themselves (the nodes' `min_*_subscribers`).
        """
        topics = {"/clock", "/joint_torques", *rec.own_types}
        if not self.a.no_hidden:
            topics.add(HIDDEN_STATE_TOPIC)
        return topics

    def _play(self, node: LauncherNode, executor: object, launcher: Launcher) -> str:
        future = node.start_client.call_async(Trigger.Request())
        t_start = time.monotonic()
        while not future.done() and time.monotonic() - t_start < 10.0:
            spin_for(executor, 0.05)
        if not future.done() or not future.result().success:
            return "start_failed"
        self._log(f"running {self.scenario.duration_s:g} s of sim time ({self.a.mode})")
        end_ns = lockstep.seconds_to_ns(self.scenario.duration_s)
        wall0 = time.perf_counter()
        last_total, last_change = -1, time.monotonic()
        next_report = 5.0
        max_wall = self.a.max_wall
        while True:
            spin_for(executor, 0.05)
            rec = node.recorder
            now = time.monotonic()
            if rec.own_total() != last_total:  # the graph is quiet once the sim is done
                last_total, last_change = rec.own_total(), now
            if self.stop_requested:
                return "interrupted"
            if launcher.failed():
                return "node_failed"
            if rec.clock_ns >= end_ns and now - last_change > 0.5:
                return "completed"
            if now - t_start > max_wall:
                return "wall_timeout"
            sim_s = rec.clock_ns * 1e-9
            if sim_s >= next_report:
                wall = time.perf_counter() - wall0
                self._log(f"t = {sim_s:5.1f} s sim, {wall:6.1f} s wall (RTF {sim_s / wall:.2f})")
                next_report += 5.0
            node.poll(discover=int(now * 2) != int((now - 0.05) * 2))

    def _report(
        self, status: str, codes: dict, cmd_published: int, launcher: Launcher, wall_s: float
    ) -> dict[str, object]:
        result: dict[str, object] = {
            "status": status,
            "out_dir": str(self.out),
            "exit_codes": codes,
        }
        if status in ("node_failed", "startup_timeout", "start_failed"):
            for n in launcher.nodes:
                if n.returncode() not in (None, 0) or status != "node_failed":
                    self._log(f"{n.name} (exit {n.returncode()}):\n{n.log_tail()}")
        stats = {}
        for path in sorted(self.stats_dir.glob("*.json")):
            try:
                stats[path.stem] = json.loads(path.read_text())
            except ValueError:
                pass
        published: dict[str, int] = {"/cmd_vel": cmd_published}
        for s in stats.values():
            published.update(s.get("published", {}))
        result["published"] = dict(sorted(published.items()))
        result["node_stats"] = stats
        rec = getattr(self, "recorder_report", {})
        result["recorder"] = rec
        try:
            data = self.data = read_bag(self.bag_path)  # kept for --video / --tf
        except Exception as exc:  # an empty or missing bag after a failed start
            result["error"] = f"cannot read the bag: {exc}"
            result["integrity"] = integrity.check(published, None, {}, {}, result["error"])
            return result
        result["recorded"] = dict(sorted(data.counts.items()))
        result["integrity"] = check = integrity.check(
            published, data.type_counts, rec.get("own_types", {}),
            rec.get("foreign_publishers", {}),
        )  # fmt: skip
        result["missing"] = check["missing"]
        sim = stats.get("anymal_sim", {})
        result["sim_s"] = sim.get("sim_s")
        result["sim_wall_s"] = sim.get("wall_s")
        if sim.get("wall_s"):
            result["real_time_factor"] = sim["sim_s"] / sim["wall_s"]
        result["controller_tick_ms_p99"] = stats.get("rl2_controller", {}).get("tick_ms_p99")
        result["lockstep_deviations"] = deviations = lockstep_deviations(stats)
        if self.a.mode == "lockstep" and any(deviations.values()):
            self._log(f"the run left the schedule (not reproducible step for step): {deviations}")
        result["wall_s"] = wall_s
        result["launcher_cpu_s"] = getattr(self, "launcher_cpu_s", None)
        try:
            summary = summarize(data)
        except ValueError as exc:
            result["error"] = f"cannot summarize: {exc}"
            return result
        result["summary"] = summary
        if not self.a.no_plot:
            from anymal_bringup.plot import plot_run

            result["plot"] = str(plot_run(data, summary, self.out / "slip_test.png"))
        return result
