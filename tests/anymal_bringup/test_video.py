"""`--video`: a bag replayed (kinematics only) into an H.264 MP4 with one frame per 40 ms."""

from __future__ import annotations

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from anymal_bringup import analyze, bag_data
from anymal_sim import constants, lockstep
from anymal_sim.model import build_model

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
DURATION_S = 2.0


def _header(ns: int, frame: str = ""):
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _vec(x, y, z):
    return T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def write_walk_bag(path, duration_s: float = DURATION_S, topics=("/joint_states", "/odom")):
    """Synthetic 200 Hz walk: base at 0.5 m/s, legs swinging, friction 1.0 then 0.1 at 1 s."""
    types = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/odom": "nav_msgs/msg/Odometry",
        "/cmd_vel": "geometry_msgs/msg/TwistStamped",
        "/anymal_sim/applied_friction": "std_msgs/msg/Float64MultiArray",
    }
    dim_t, lay_t = T["std_msgs/msg/MultiArrayDimension"], T["std_msgs/msg/MultiArrayLayout"]
    layout = lay_t(dim=[dim_t(label="x", size=4, stride=4)], data_offset=0)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, types[t], typestore=TS) for t in (*topics, "/cmd_vel",
                 "/anymal_sim/applied_friction")}  # fmt: skip

        def put(topic, ns, msg):
            if topic in conns:
                w.write(conns[topic], ns, bytes(TS.serialize_cdr(msg, msg.__msgtype__)))

        for t_s, mu in ((0.0, 1.0), (1.0, 0.1)):
            arr = T["std_msgs/msg/Float64MultiArray"](
                layout=layout, data=np.array([mu, mu, mu, t_s])
            )
            put("/anymal_sim/applied_friction", lockstep.seconds_to_ns(t_s), arr)
        twist_t = T["geometry_msgs/msg/Twist"]
        cmd = twist_t(linear=_vec(0.5, 0, 0), angular=_vec(0, 0, 0))
        put("/cmd_vel", 0, T["geometry_msgs/msg/TwistStamped"](header=_header(0), twist=cmd))
        for k in range(round(duration_s / constants.PHYSICS_DT_S) + 1):
            ns, t = lockstep.step_stamp_ns(k), k * constants.PHYSICS_DT_S
            q = constants.DEFAULT_JOINT_POS_RAD + 0.3 * np.sin(2 * np.pi * 2.0 * t + np.arange(12))
            js = T["sensor_msgs/msg/JointState"](
                header=_header(ns), name=list(constants.JOINT_NAMES), position=q,
                velocity=np.zeros(12), effort=np.zeros(12),
            )  # fmt: skip
            put("/joint_states", ns, js)
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.5 * t, y=0.0, z=0.55),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            odom = T["nav_msgs/msg/Odometry"](
                header=_header(ns, "odom"), child_frame_id="base",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist_t(linear=_vec(0.5, 0, 0), angular=_vec(0, 0, 0)),
                    covariance=np.zeros(36),
                ),
            )  # fmt: skip
            put("/odom", ns, odom)


def _require_gl_and_ffmpeg():
    ffmpeg = pytest.importorskip(
        "imageio_ffmpeg", reason="the 'video' extra (imageio-ffmpeg) is not installed"
    )
    from anymal_sim.render import FrameRenderer

    try:
        FrameRenderer(16, 16).close()
    except Exception as exc:  # no EGL/OSMesa/GLFW context on this machine
        pytest.skip(f"no OpenGL backend for MuJoCo offscreen rendering: {exc}")
    return ffmpeg


def test_render_model_has_the_physics_models_dynamics():
    import mujoco

    from anymal_sim.render import TRACK_CAMERA, build_render_model

    phys, vis = build_model(), build_render_model()
    for name in ("nbody", "njnt", "ngeom", "nq", "nv", "nu", "nsensor"):
        assert getattr(phys, name) == getattr(vis, name), name
    arrays = (
        "body_mass", "body_inertia", "body_pos", "body_quat", "body_ipos", "body_iquat",
        "geom_size", "geom_pos", "geom_quat", "geom_friction", "geom_type", "geom_contype",
        "geom_conaffinity", "geom_condim", "geom_priority", "geom_solimp", "geom_solref",
        "jnt_type", "jnt_axis", "jnt_range", "jnt_pos", "dof_damping", "dof_armature",
        "dof_frictionloss", "actuator_gainprm", "actuator_biasprm", "actuator_forcerange",
    )  # fmt: skip
    ground = phys.geom(constants.GROUND_GEOM).id
    for name in arrays:
        a, b = getattr(phys, name).copy(), getattr(vis, name).copy()
        if name == "geom_size":  # a plane's size is drawn only: it collides as infinite
            assert phys.geom_type[ground] == mujoco.mjtGeom.mjGEOM_PLANE
            a[ground] = b[ground] = 0
        np.testing.assert_array_equal(a, b, err_msg=name)
    # The proof: the same state stepped in both models stays bit-identical (falls, lands, rests).
    d_phys, d_vis = mujoco.MjData(phys), mujoco.MjData(vis)
    for _ in range(300):
        mujoco.mj_step(phys, d_phys)
        mujoco.mj_step(vis, d_vis)
    assert d_phys.ncon > 0
    np.testing.assert_array_equal(d_phys.qpos, d_vis.qpos)
    np.testing.assert_array_equal(d_phys.qvel, d_vis.qvel)
    assert (
        phys.ncam == 0 and vis.camera(TRACK_CAMERA).mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    )
    for field in ("timestep", "integrator", "cone", "noslip_iterations", "impratio"):
        assert getattr(phys.opt, field) == getattr(vis.opt, field), field


def test_two_second_bag_renders_to_an_h264_mp4_with_one_frame_per_40_ms(tmp_path):
    ffmpeg = _require_gl_and_ffmpeg()
    from anymal_bringup.video import VIDEO_FPS, VIDEO_NAME

    bag = tmp_path / "bag"
    write_walk_bag(bag)
    assert analyze.main([str(bag), "--video"]) == 0
    out = tmp_path / VIDEO_NAME
    meta = next(ffmpeg.read_frames(str(out)))
    assert meta["codec"].startswith("h264"), meta
    assert meta["fps"] == VIDEO_FPS
    n_frames, secs = ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == round(DURATION_S * VIDEO_FPS) + 1  # frames at 0, 40 ms, ..., 2 s
    assert abs(secs - DURATION_S) <= 1.0 / VIDEO_FPS + 1e-6


def test_frames_show_the_overlay_and_the_friction_tint(tmp_path):
    _require_gl_and_ffmpeg()
    from anymal_bringup.video import iter_frames, read_odom_orientation

    bag = tmp_path / "bag"
    write_walk_bag(bag)
    data = bag_data.read_bag(bag)
    frames = list(iter_frames(data, *read_odom_orientation(bag), width=160, height=96))
    assert len(frames) == 51 and frames[0].shape == (96, 160, 3)
    # Bottom rows are ground: ice (mu 0.1, after 1 s) is bluer than dry ground (mu 1.0).
    dry, ice = frames[0][-10:].reshape(-1, 3).mean(0), frames[-1][-10:].reshape(-1, 3).mean(0)
    assert ice[2] - ice[0] > dry[2] - dry[0] + 20


def test_video_on_a_bag_without_states_is_a_one_line_error(tmp_path, capsys):
    bag = tmp_path / "bag"
    write_walk_bag(bag, topics=())
    assert analyze.main([str(bag), "--video"]) == 1
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--video needs /joint_states and /odom" in err, err


def test_tf_bag_replays_the_robot_with_mujocos_foot_positions(tmp_path):
    import mujoco
    from rosbags.highlevel import AnyReader

    from anymal_bringup.tf_bag import write_tf_bag

    bag = tmp_path / "bag"
    write_walk_bag(bag, duration_s=0.2)
    out = write_tf_bag(bag)
    tfs, description = {}, None
    with AnyReader([out], default_typestore=TS) as reader:
        for conn, _t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/robot_description":
                description = msg.data
                continue
            for t in msg.transforms:  # the last transform of each frame: the state at 0.2 s
                tr, r = t.transform.translation, t.transform.rotation
                tfs[t.child_frame_id] = (t.header.frame_id, (tr.x, tr.y, tr.z),
                                         (r.w, r.x, r.y, r.z))  # fmt: skip
    assert description is not None and "<robot" in description

    def world(frame):
        if frame == "odom":
            return np.zeros(3), np.array([1.0, 0, 0, 0])
        parent, xyz, quat = tfs[frame]
        p, q = world(parent)
        rotated, out_q = np.zeros(3), np.zeros(4)
        mujoco.mju_rotVecQuat(rotated, np.array(xyz), q)
        mujoco.mju_mulQuat(out_q, q, np.array(quat))
        return p + rotated, out_q

    data = bag_data.read_bag(bag)
    model = build_model()
    d = mujoco.MjData(model)
    d.qpos[0:3], d.qpos[3:7] = data.pos_w[-1], (1, 0, 0, 0)
    for name, value in zip(constants.JOINT_NAMES, data.q[-1]):
        d.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, d)
    for foot in constants.FOOT_NAMES:
        err = np.linalg.norm(world(foot)[0] - d.site_xpos[model.site(foot).id])
        assert err < 1e-3, (foot, err)


def test_after_run_reports_a_failed_render_instead_of_raising(tmp_path):
    from anymal_bringup.run_outputs import after_run

    bag = tmp_path / "bag"
    write_walk_bag(bag, topics=())
    result = after_run(bag, video=True, tf=True)
    assert {k for k in result if k.endswith("error")} == {"video_error", "tf_bag_error"}
    assert "video" not in result and result["video_wall_s"] >= 0
    assert "--video needs /joint_states" in result["tf_bag_error"]
