"""The device-resident env: the same formulas on torch tensors as on numpy arrays.

Two layers: the formulas themselves (readings, observation, rewards, height scan) on random
inputs, float64 numpy against float64 torch, which needs no Warp; and the whole env on the Warp
world's CPU device with `arrays="torch"` (state as zero-copy torch views) against the same env
with `arrays="numpy"` (state copied to the host), which needs the gpu extra.
"""

import numpy as np
import pytest
import torch

from anymal_sim import constants
from anymal_sim.world_readings import _quat_to_rotmat, contact_point_slip_xy, yaw_from_quat
from rl2_controller import observation as obs_lib
from rl2_controller import rewards as rew
from terrain_manager.height_scan import height_scan
from terrain_manager.terrain import TerrainConfig, build_terrain
from training.rl.reward_shaping import training_reward

N = 7
TOL = {"rtol": 1e-4, "atol": 1e-4}  # torch (float32) env against numpy (float64) env


def _random_inputs(seed: int = 0) -> dict[str, np.ndarray]:
    g = np.random.default_rng(seed)
    return {
        "command": g.uniform(-1, 1, (N, 3)),
        "base_lin_vel_b": g.normal(0, 0.5, (N, 3)),
        "base_ang_vel_b": g.normal(0, 0.5, (N, 3)),
        "joint_torque_nm": g.normal(0, 30, (N, 12)),
        "joint_acc_rad_s2": g.normal(0, 100, (N, 12)),
        "action": g.normal(0, 1, (N, 12)),
        "last_action": g.normal(0, 1, (N, 12)),
        "first_contact": g.random((N, 4)) < 0.3,
        "last_air_time_s": g.uniform(0, 1, (N, 4)),
        "thigh_contacts": g.random((N, 4)) < 0.2,
        "foot_contact_slip_m_s": g.uniform(0, 0.3, (N, 4)),
        "base_height_m": g.uniform(0.3, 0.6, N),
        "ground_friction": g.uniform(0, 1, N),
        "air_time_s": g.uniform(0, 2, (N, 4)),
        "stance_share": g.uniform(0, 1, (N, 4)),
    }


def _torch(values: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    return {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in values.items()}


def test_every_reward_term_is_the_same_on_numpy_and_torch():
    weights = rew.RewardWeights(
        feet_slide=-0.25, feet_slide_grip=-1.0, base_height_l2=-10.0, feet_held_up=-1.0,
        feet_stance_balance=-20.0,
    )  # fmt: skip
    x = _random_inputs()
    on_numpy = rew.reward_terms(weights, **x)
    on_torch = rew.reward_terms(weights, **_torch(x))
    assert set(on_numpy) == set(on_torch) == set(weights.as_dict())
    for name, value in on_numpy.items():
        assert isinstance(on_torch[name], torch.Tensor), name
        np.testing.assert_allclose(on_torch[name].numpy(), value, rtol=1e-12, err_msg=name)
    fell = x["thigh_contacts"][:, 0]
    shaped = training_reward(on_numpy, {"dof_torques_l2"}, 0.5, True, fell, -2.0)
    shaped_t = training_reward(
        on_torch, {"dof_torques_l2"}, 0.5, True, torch.from_numpy(fell), -2.0
    )
    np.testing.assert_allclose(shaped_t.numpy(), shaped, rtol=1e-12)


def test_feet_air_time_timers_run_the_same_on_numpy_and_torch():
    contacts = np.random.default_rng(1).random((30, N, 4)) < 0.5
    a, b = rew.FeetAirTime(N), rew.FeetAirTime(N, like=torch.zeros(1, dtype=torch.float64))
    for c in contacts:
        first_a, air_a = a.update(c, 0.02)
        first_b, air_b = b.update(torch.from_numpy(c), 0.02)
        np.testing.assert_array_equal(first_b.numpy(), first_a)
        np.testing.assert_allclose(air_b.numpy(), air_a, rtol=1e-12)
    b.reset(torch.tensor([0, 3]))
    assert float(b.air_time_s[[0, 3]].abs().sum()) == 0.0


@pytest.mark.parametrize("observation", sorted(obs_lib.OBSERVATIONS))
def test_the_observation_is_the_same_on_numpy_and_torch(observation):
    g = np.random.default_rng(2)
    parts = [g.normal(size=(N, k)) for k in (3, 3, 3, 3, 12, 12, 12, obs_lib.HEIGHT_SCAN_POINTS)]
    on_numpy = obs_lib.build_observation(*parts, observation=observation)
    on_torch = obs_lib.build_observation(*map(torch.from_numpy, parts), observation=observation)
    assert on_torch.dtype == torch.float32 and on_numpy.dtype == np.float32
    np.testing.assert_array_equal(on_torch.numpy(), on_numpy)


def test_the_readings_and_the_height_scan_are_the_same_on_numpy_and_torch():
    g = np.random.default_rng(3)
    q = g.normal(size=(N, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    qt = torch.from_numpy(q)
    np.testing.assert_allclose(_quat_to_rotmat(qt).numpy(), _quat_to_rotmat(q), rtol=1e-12)
    np.testing.assert_allclose(yaw_from_quat(qt).numpy(), yaw_from_quat(q), rtol=1e-12)
    v, w = g.normal(size=(N, 4, 3)), g.normal(size=(N, 4, 3))
    slip = contact_point_slip_xy(torch.from_numpy(v), torch.from_numpy(w), 0.03)
    np.testing.assert_allclose(slip.numpy(), contact_point_slip_xy(v, w, 0.03), rtol=1e-12)
    terrain = build_terrain(TerrainConfig(kind="random_rough", num_levels=2, border_m=1.0))
    half_x, half_y = terrain.half_extent_m
    pos = np.column_stack([g.uniform(-half_x, half_x, N), g.uniform(-half_y, half_y, N),
                           g.uniform(0.3, 0.7, N)])  # fmt: skip
    pos[0, :2] = (half_x + 5.0, -half_y - 5.0)  # beyond the edge: the clamped border
    yaw = g.uniform(-np.pi, np.pi, N)
    for t in (terrain, None):
        on_numpy = height_scan(t, pos, yaw)
        on_torch = height_scan(t, torch.from_numpy(pos), torch.from_numpy(yaw))
        np.testing.assert_allclose(on_torch.numpy(), on_numpy, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------- the whole env on Warp
def _warp_env(arrays: str, actuator=None):
    pytest.importorskip("mujoco_warp", reason="the Warp backend needs the gpu extra: .[gpu]")
    from training.task.env_config import EnvConfig, PushConfig
    from training.task.locomotion_env import LocomotionEnv

    cfg = EnvConfig(
        friction="RI", friction_ri_interval_s=(0.2, 0.4), observation_noise=False,
        backend="warp", arrays=arrays, episode_length_s=0.5,
        push=PushConfig(interval_s=(0.1, 0.3)),
        reward_weights=rew.RewardWeights(
            feet_slide=-0.25, feet_slide_grip=-1.0, base_height_l2=-10.0, feet_held_up=-1.0,
            feet_stance_balance=-20.0,
        ),  # fmt: skip
    )  # fmt: skip
    return LocomotionEnv(cfg, num_envs=3, actuator=actuator, seed=5)


def test_the_env_on_torch_arrays_steps_like_the_env_on_numpy_arrays():
    """40 steps with resets (0.5 s episodes), pushes and RI friction changes.

    The torch env computes the joint targets in float32, the numpy env in float64, so the two
    physics states drift apart by rounding that contacts amplify (1e-6 after one step, 1e-3
    after 20, up to 0.1 rad/s in a joint speed just before the episode ends). Values are
    compared tightly while that drift is small (the first 10 steps, and the first step of the
    new episodes, which start from the same exactly-written state); episode events (falls,
    time-outs, which envs reset, their friction) must agree throughout.
    """
    host, device = _warp_env("numpy"), _warp_env("torch")
    import warp as wp

    assert device.world._qpos.data_ptr() == wp.to_torch(device.world._d.qpos).data_ptr()
    obs_h, obs_d = host.reset(), device.reset()
    assert isinstance(obs_d, torch.Tensor) and obs_d.dtype == torch.float32
    actions = np.random.default_rng(0).uniform(-0.5, 0.5, (40, 3, 12))
    ended, just_reset = 0, False
    for step, a in enumerate(actions):
        obs_h, r_h, term_h, trunc_h, info_h = host.step(a)
        obs_d, r_d, term_d, trunc_d, info_d = device.step(torch.from_numpy(a).float())
        np.testing.assert_array_equal(term_d.numpy(), term_h)
        np.testing.assert_array_equal(trunc_d.numpy(), trunc_h)
        assert ("episode" in info_h) == ("episode" in info_d)
        if step < 10 or just_reset:
            np.testing.assert_allclose(obs_d.numpy(), obs_h, **TOL)
            np.testing.assert_allclose(r_d.numpy(), r_h, **TOL)
            for name, value in info_h["reward_terms"].items():
                np.testing.assert_allclose(info_d["reward_terms"][name].numpy(), value, **TOL)
            np.testing.assert_allclose(
                device.privileged_observation().numpy(), host.privileged_observation(), **TOL
            )
            np.testing.assert_allclose(
                device.estimator_targets().numpy(), host.estimator_targets(), **TOL
            )
        just_reset = "episode" in info_h
        if just_reset:
            ended += len(info_h["episode"]["env_ids"])
            ids_h, ids_d = info_h["episode"]["env_ids"], info_d["episode"]["env_ids"]
            np.testing.assert_array_equal(ids_d, ids_h)
            assert isinstance(info_d["episode"]["return"], np.ndarray)  # logs are host data
        np.testing.assert_allclose(device.world.ground_friction(), host.world.ground_friction())
    assert ended >= 3  # every env was reset at least once inside the window


def test_the_learned_actuator_keeps_its_tensors_on_the_device_under_torch_arrays():
    from actuator_net.net import DeviceLearnedActuator, LearnedActuator

    host = _warp_env("numpy", LearnedActuator(3))
    drive = DeviceLearnedActuator(3, "cpu")
    device = _warp_env("torch", drive)
    host.reset(), device.reset()
    seen = []
    torques = drive.torques
    drive.torques = lambda *x: seen.append([type(t).__name__ for t in x]) or torques(*x)
    for a in np.random.default_rng(1).uniform(-0.5, 0.5, (5, 3, 12)):
        obs_h = host.step(a)[0]
        obs_d = device.step(torch.from_numpy(a))[0]
        np.testing.assert_allclose(obs_d.numpy(), obs_h, **TOL)
    assert len(seen) == 5 * constants.DECIMATION and {n for s in seen for n in s} == {"Tensor"}


def test_torch_arrays_on_the_c_mujoco_backend_are_refused():
    from training.task.env_config import EnvConfig

    with pytest.raises(ValueError, match="needs env.backend 'warp'"):
        EnvConfig(arrays="torch")
    with pytest.raises(ValueError, match="env.arrays must be one of"):
        EnvConfig(arrays="cupy")
