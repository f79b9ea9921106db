"""MJWarp backend: the same model on Warp's CPU device tracks C MuJoCo (BatchWorld).

Skipped without the gpu extra (`bash setup.sh --gpu`, which the README's test command runs).
The first run compiles Warp's kernels (~1 min on 2 cores, cached in ~/.cache/warp).
"""

import numpy as np
import pytest

from anymal_sim import constants
from anymal_sim.batch_world import BatchWorld

pytest.importorskip("mujoco_warp", reason="the Warp backend needs the gpu extra: .[gpu]")

from anymal_sim.warp_world import WarpUnavailableError, WarpWorld, check_device  # noqa: E402

MU = np.array([1.0, 0.1])
# Max |C MuJoCo - MJWarp| after 50 policy steps (200 physics steps) of the same PD law, per
# world. Warp computes in float32 and its Newton solver stops at the same 4 iterations in another
# order: on μ 1.0 the difference stays ~1e-4 (docs/GPU.md); on μ 0.1 the feet slide, which
# amplifies it (~1 cm, ~0.04 rad measured). The bounds leave ~3x margin.
BASE_TOL_M = np.array([1e-3, 0.04])
JOINT_TOL_RAD = np.array([0.01, 0.12])


def _pd(q: np.ndarray, qd: np.ndarray, target: np.ndarray) -> np.ndarray:
    return np.clip(80.0 * (target - q) - 2.0 * qd, -80.0, 80.0)


@pytest.fixture(scope="module")
def worlds():
    cpu, warp = BatchWorld(2, nthread=0), WarpWorld(2, "cpu")
    for w in (cpu, warp):
        w.set_ground_friction(np.arange(2), MU)
    return cpu, warp


def test_fifty_policy_steps_on_warp_track_c_mujoco_at_mu_1_and_0_1(worlds):
    cpu, warp = worlds
    np.testing.assert_allclose(warp.ground_friction(), MU, rtol=1e-6)
    worst_base, worst_joint = np.zeros(2), np.zeros(2)
    for k in range(50):
        wave = 0.3 * np.sin(2 * np.pi * 1.5 * k * constants.POLICY_DT_S + np.arange(12))
        target = np.tile(constants.DEFAULT_JOINT_POS_RAD + wave, (2, 1))
        for _ in range(constants.DECIMATION):
            cpu.step(_pd(cpu.joint_pos_rad, cpu.joint_vel_rad_s, target))
            warp.step(_pd(warp.joint_pos_rad, warp.joint_vel_rad_s, target))
        worst_base = np.maximum(worst_base, np.abs(cpu.base_pos_w - warp.base_pos_w).max(axis=1))
        worst_joint = np.maximum(
            worst_joint, np.abs(cpu.joint_pos_rad - warp.joint_pos_rad).max(axis=1)
        )
    print(f"max |C MuJoCo - MJWarp| at mu {MU}: base {worst_base} m, joints {worst_joint} rad")
    assert np.all(worst_base < BASE_TOL_M), worst_base
    assert np.all(worst_joint < JOINT_TOL_RAD), worst_joint
    assert cpu.base_pos_w[0, 2] > 0.3  # the robot is still up: the comparison means something


def test_reset_puts_both_backends_in_the_same_standing_pose(worlds):
    cpu, warp = worlds
    cpu.reset(np.arange(2))
    warp.reset(np.arange(2))
    np.testing.assert_allclose(warp.base_pos_w, cpu.base_pos_w, atol=1e-6)
    np.testing.assert_allclose(warp.joint_pos_rad, cpu.joint_pos_rad, atol=1e-6)


def test_bad_torques_and_friction_are_refused(worlds):
    _, warp = worlds
    with pytest.raises(ValueError, match="shape"):
        warp.step(np.zeros((3, 12)))
    with pytest.raises(ValueError, match="NaN"):
        warp.step(np.full((2, 12), np.nan))
    with pytest.raises(ValueError, match=">= 0"):
        warp.set_ground_friction(np.arange(2), -1.0)


def test_cuda_without_a_gpu_is_one_clear_error():
    import warp as wp

    wp.init()
    if wp.get_cuda_device_count() > 0:
        pytest.skip("this machine has a CUDA device")
    with pytest.raises(WarpUnavailableError, match="no CUDA device"):
        check_device("cuda")
    with pytest.raises(WarpUnavailableError, match="unknown Warp device"):
        check_device("tpu")
