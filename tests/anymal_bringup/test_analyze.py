"""`anymal_analyze`: the summary recomputed from a bag scores like the training env."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from anymal_bringup.analyze import main
from anymal_bringup.bag_data import BagData, read_bag
from anymal_bringup.report import format_summary
from anymal_bringup.scoring import policy_steps, summarize, time_above_s
from anymal_sim import constants, lockstep
from rl2_controller import rewards as rew

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def _time(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ns: int, frame: str = ""):
    return T["std_msgs/msg/Header"](stamp=_time(ns), frame_id=frame)


def _vec(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def write_synthetic_bag(
    path, steps=2000, fall_at_s=None, pad_joint_states=False, foreign=False, estimate_lag_s=None
):
    """A 200 Hz run: forward speed 0.5 m/s under a 0.6 m/s command, friction change at 5 s.

    `estimate_lag_s`: also a controller ground estimate, μ̂ = the old μ until that long after
    the change, then the new one.
    """
    rng = np.random.default_rng(0)
    js_t, od_t = T["sensor_msgs/msg/JointState"], T["nav_msgs/msg/Odometry"]
    arr_t, dim_t = T["std_msgs/msg/Float64MultiArray"], T["std_msgs/msg/MultiArrayDimension"]
    lay_t = T["std_msgs/msg/MultiArrayLayout"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {
            name: w.add_connection(name, t, typestore=TS)
            for name, t in [
                ("/joint_states", "sensor_msgs/msg/JointState"),
                ("/odom", "nav_msgs/msg/Odometry"),
                ("/contacts", "std_msgs/msg/Float64MultiArray"),
                ("/joint_targets", "sensor_msgs/msg/JointState"),
                ("/cmd_vel", "geometry_msgs/msg/TwistStamped"),
                ("/anymal_sim/applied_friction", "std_msgs/msg/Float64MultiArray"),
                ("/anymal_sim/reset_event", "std_msgs/msg/Header"),
                ("/rl2_controller/ground_estimate", "sensor_msgs/msg/JointState"),
            ]
        }

        def put(topic, ns, msg):
            raw = bytes(TS.serialize_cdr(msg, msg.__msgtype__))
            if pad_joint_states and topic == "/joint_states":
                raw += b"\x00\x00\x00\x00"  # the Fast-CDR trailing padding of some writers
            w.write(conns[topic], ns, raw)

        layout = lay_t(dim=[dim_t(label="x", size=4, stride=4)], data_offset=0)
        for t_s, static, dynamic in ((0.0, 1.0, 1.0), (5.0, 0.3, 0.2)):
            fr = arr_t(layout=layout, data=np.array([static, dynamic, min(static, dynamic), t_s]))
            put("/anymal_sim/applied_friction", lockstep.seconds_to_ns(t_s), fr)
        twist_t, ts_t = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistStamped"]
        cmd = ts_t(header=_header(0), twist=twist_t(linear=_vec(0.6, 0, 0), angular=_vec(0, 0, 0)))
        put("/cmd_vel", 0, cmd)
        names = list(constants.JOINT_NAMES)
        for k in range(steps + 1):
            ns = lockstep.step_stamp_ns(k)
            q = constants.DEFAULT_JOINT_POS_RAD + 0.01 * rng.standard_normal(12)
            qd, tau = rng.standard_normal(12), 10 * rng.standard_normal(12)
            put("/joint_states", ns, js_t(header=_header(ns), name=names, position=q,
                                         velocity=qd, effort=tau))  # fmt: skip
            speed = 0.5 if k * 0.005 < 5.0 else (0.0 if k * 0.005 < 6.0 else 0.55)
            pose_t, posec_t = (
                T["geometry_msgs/msg/Pose"],
                T["geometry_msgs/msg/PoseWithCovariance"],
            )
            twc_t = T["geometry_msgs/msg/TwistWithCovariance"]
            pose = pose_t(
                position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.5),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            tw = twist_t(linear=_vec(speed, 0, 0), angular=_vec(0, 0, 0))
            put("/odom", ns, od_t(header=_header(ns, "odom"), child_frame_id="base",
                                  pose=posec_t(pose=pose, covariance=np.zeros(36)),
                                  twist=twc_t(twist=tw, covariance=np.zeros(36))))  # fmt: skip
            forces = (50.0 if (k // 40) % 2 == 0 else 0.0) * np.ones(4)
            slip = np.full(4, 0.1)
            contacts = np.r_[forces, slip, np.zeros(4)]
            put("/contacts", ns, arr_t(layout=layout, data=contacts))
            if k % 4 == 0:
                tg = constants.DEFAULT_JOINT_POS_RAD + 0.5 * 0.1
                zero = np.zeros(12)
                target = js_t(
                    header=_header(ns), name=names, position=tg, velocity=zero, effort=zero
                )
                put("/joint_targets", ns, target)
                if estimate_lag_s is not None:
                    mu_hat = 1.0 if k * 0.005 < 5.0 + estimate_lag_s else 0.2
                    est = js_t(header=_header(ns), name=["mu", "base_lin_vel_x"],
                               position=np.array([mu_hat, 0.5]), velocity=np.zeros(0),
                               effort=np.zeros(0))  # fmt: skip
                    put("/rl2_controller/ground_estimate", ns, est)
            if fall_at_s is not None and k == round(fall_at_s / 0.005):
                put("/anymal_sim/reset_event", ns, _header(ns, "fall"))
        if foreign:  # what other participants of the domain publish into the bag
            put_foreign(w, conns)


def put_foreign(w, conns):
    js_t = T["sensor_msgs/msg/JointState"]
    six, z6 = [f"j{i}" for i in range(6)], np.zeros(6)
    for ns in (5_000_000, 10**15, 7_000_001):  # on the grid, far beyond the run, off the grid
        msg = js_t(header=_header(ns), name=six, position=z6, velocity=z6, effort=z6)
        w.write(conns["/joint_states"], ns, bytes(TS.serialize_cdr(msg, msg.__msgtype__)))
        z12 = np.zeros(12)
        msg = js_t(header=_header(ns), name=list(constants.JOINT_NAMES), position=z12,
                   velocity=z12, effort=z12)  # fmt: skip
        if ns != 5_000_000:
            w.write(conns["/joint_states"], ns, bytes(TS.serialize_cdr(msg, msg.__msgtype__)))
    clock = w.add_connection("/clock", "rosgraph_msgs/msg/Clock", typestore=TS)
    for ns in range(
        0, lockstep.seconds_to_ns(10.0) + 1, 20_000_000
    ):  # the run's clock bounds time
        msg = T["rosgraph_msgs/msg/Clock"](clock=_time(ns))
        w.write(clock, ns, bytes(TS.serialize_cdr(msg, msg.__msgtype__)))
    text = w.add_connection("/odom", "std_msgs/msg/String", typestore=TS)
    raw = bytes(TS.serialize_cdr(T["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    w.write(text, 0, raw)
    fake = _header(3_000_000, "fall")  # off the 5 ms grid: no state of the run has this time
    w.write(
        conns["/anymal_sim/reset_event"],
        3_000_000,
        bytes(TS.serialize_cdr(fake, fake.__msgtype__)),
    )


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "bag"
    write_synthetic_bag(path, fall_at_s=8.0)
    return path


def test_read_bag_aligns_topics_on_the_physics_grid(bag):
    data = read_bag(bag)
    assert data.counts["/joint_states"] == 2001 and data.counts["/joint_targets"] == 501
    assert data.state_ns.size == data.odom_ns.size == data.contacts.shape[0] == 2001
    assert [f[0] for f in data.friction] == [0, lockstep.seconds_to_ns(5.0)]
    assert data.resets == [(lockstep.seconds_to_ns(8.0), "fall")]


def test_policy_step_rewards_equal_the_training_kernels(bag):
    data = read_bag(bag)
    steps = policy_steps(data)
    assert steps.t_s.size == 500
    i = 7  # step from tick k = 28 to k1 = 32, recomputed by hand
    k, k1 = 4 * i, 4 * i + 4
    feet = rew.FeetAirTime(1)
    last = np.zeros((1, 12))
    for j in range(i + 1):
        row = data.contacts[4 * j + 4]
        first, air = feet.update(
            (row[0:4] > constants.CONTACT_FORCE_THRESHOLD_N)[None], constants.POLICY_DT_S
        )
    action = np.full((1, 12), 0.1)
    last = action if i > 0 else last
    terms = rew.reward_terms(
        rew.RewardWeights(), np.array([[0.6, 0.0, 0.0]]), data.lin_vel_b[k1][None],
        data.ang_vel_b[k1][None], data.tau[k1][None],
        ((data.qd[k1] - data.qd[k]) / constants.POLICY_DT_S)[None], action, last, first, air,
        np.zeros((1, 4), dtype=bool), constants.POLICY_DT_S,
    )  # fmt: skip
    assert steps.reward[i] == pytest.approx(sum(v[0] for v in terms.values()), rel=1e-12)
    assert steps.lin_err[i] == pytest.approx(0.1)


def test_time_above_threshold_uses_the_centred_window():
    t = np.arange(0, 10, constants.POLICY_DT_S)
    err = np.where((t >= 5.0) & (t < 6.0), 0.6, 0.05)
    assert time_above_s(t, err, 5.0, 10.0, 0.25, 0.5) == pytest.approx(1.06, abs=0.05)
    assert time_above_s(t, err, 0.0, 5.0, 0.25, 0.5) == 0.0


def test_summary_segments_falls_slip_and_return(bag):
    s = summarize(read_bag(bag))
    first, second = s["segments"]
    assert (first["start_s"], first["end_s"], second["start_s"]) == (0.0, 5.0, 5.0)
    assert second["mujoco_mu"] == 0.2 and not first["friction_change"]
    assert first["recovery_time_s"] is None and second["friction_change"]
    # error 0.6 m/s for 1 s after the change, then tracking held: ~1 s (speed lags a step)
    assert second["recovery_time_s"] == pytest.approx(1.0, abs=0.05)
    assert second["identification_time_s"] is None  # no estimator in this bag
    assert s["adaptation"]["friction_changes"] == 1 and s["adaptation"]["identified"] is None
    assert first["falls"] == 0 and second["falls"] == 1 and s["falls"] == 1
    assert first["foot_slip_m"] == pytest.approx(1000 * 0.4 * constants.PHYSICS_DT_S)
    assert s["return"] == pytest.approx(first["return"] + second["return"])
    assert first["return_per_20s"] == pytest.approx(first["return"] * 4)
    text = format_summary(s)
    assert "0.20" in text and "1.0" in text and "falls" in text


def test_the_ground_estimate_gives_the_identification_time_and_its_columns(tmp_path):
    write_synthetic_bag(tmp_path / "bag", estimate_lag_s=0.3)
    data = read_bag(tmp_path / "bag")
    assert data.estimate_ns.size == 2001 // 4 + 1 and set(data.estimate) == {
        "mu",
        "base_lin_vel_x",
    }
    s = summarize(data)
    first, second = s["segments"]
    assert second["identification_time_s"] == pytest.approx(0.3, abs=0.021)
    assert first["mu_estimate_mean"] == pytest.approx(1.0)
    assert s["adaptation"]["identified"] == 1
    assert s["adaptation"]["identification_median_s"] == pytest.approx(0.3, abs=0.021)
    text = format_summary(s)
    assert "mu_hat" in text and "ident s" in text and "identified 1" in text


def test_padded_cdr_from_other_writers_is_read(tmp_path):
    path = tmp_path / "padded"
    write_synthetic_bag(path, steps=80, pad_joint_states=True)
    assert read_bag(path).state_ns.size == 81


def test_cli_prints_the_summary_and_fails_cleanly_on_a_missing_bag(bag, tmp_path, capsys):
    assert main([str(bag), "--json", str(tmp_path / "s.json")]) == 0
    assert "segment" in capsys.readouterr().out and (tmp_path / "s.json").exists()
    assert main([str(tmp_path / "nope")]) == 1


def test_foreign_messages_are_skipped_and_counted_not_fatal(bag, tmp_path):
    path = tmp_path / "foreign"
    write_synthetic_bag(path, fall_at_s=8.0, foreign=True)  # 10 s, with a /clock
    data = read_bag(path)  # a 6-joint JointState used to raise IndexError here
    assert data.skipped == {"/joint_states": 5, "/odom": 1, "/anymal_sim/reset_event": 1}
    assert data.type_counts["/odom"] == {"nav_msgs/msg/Odometry": 2001, "std_msgs/msg/String": 1}
    clean = summarize(read_bag(bag))
    dirty = summarize(data)
    assert dirty["falls"] == clean["falls"] == 1 and dirty["skipped"] == data.skipped
    assert dirty["sim_s"] == clean["sim_s"]


def test_empty_data_is_an_error_not_a_crash():
    with pytest.raises(ValueError):
        policy_steps(BagData())


def test_the_slip_test_plot_draws_the_estimate_beside_the_true_mu(tmp_path, bag):
    from PIL import Image

    from anymal_bringup.plot import plot_run

    write_synthetic_bag(tmp_path / "est", estimate_lag_s=0.3)
    heights = []
    for path in (bag, tmp_path / "est"):
        data = read_bag(path)
        png = plot_run(data, summarize(data), tmp_path / f"{path.name}.png")
        heights.append(Image.open(png).size[1])
    assert heights[1] > heights[0]  # one more panel: mu_hat vs mu
