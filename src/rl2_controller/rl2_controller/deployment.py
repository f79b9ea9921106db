"""Loading an exported policy for deployment, and the observation pieces the node computes.

ROS-free: the controller node and the sim-to-sim check (`anymal_bringup.sim2sim`) load the
policy the same way. `DeployedPolicy.load` checks the format, joint order, observation size and
action size; this adds what only a deployment knows (action scale, policy rate, default pose,
the observation variant a user asked for) and where the shipped policy lives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from anymal_sim import constants

# The v2 policy with the four-legged gait fine-tune: actuator net, asymmetric critic, estimator
# (docs/RESULTS.md, DECISIONS V13). policies/ppo_rnn_concat_rr (v1, ideal PD) and
# policies/ppo_rnn_concat_rr_v2_gait (it walks on three legs) stay for the tables made with them.
DEFAULT_POLICY = "ppo_rnn_concat_rr_v2_balance"


class DeploymentError(RuntimeError):
    """The policy cannot be deployed here: missing, corrupt or incompatible (one-line reason)."""


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """(1, 3) gravity direction in the base frame: minus the last row of R(q).

    The same float operations, in the same order, as `BatchWorld.projected_gravity_b`
    (`-_quat_to_rotmat(q)[:, 2, :]`), so the observation is bit-identical to training; only the
    row that is used is computed (8x cheaper than the full matrix; tested for equality).
    """
    w, x, y, z = (float(v) for v in quat_wxyz)
    return np.array([[-(2 * (x * z - w * y)), -(2 * (y * z + w * x)), -(1 - 2 * (x * x + y * y))]])


def default_policy_path() -> Path:
    """The shipped policy: <repo>/policies/<DEFAULT_POLICY>, else share/rl2_controller/policies."""
    candidates = [Path(__file__).resolve().parents[3] / "policies" / DEFAULT_POLICY]
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory("rl2_controller"))
        candidates.append(share / "policies" / DEFAULT_POLICY)
    except Exception:  # not installed with colcon: the source tree is the only place
        pass
    for path in candidates:
        if path.exists():
            return path
    return candidates[0]


def load_policy(path: str, backend: str = "auto", observation: str = "") -> object:
    """Load and check a policy export; raise StartupError with the reason if it is unusable.

    `observation` "" takes the export's variant; a name must equal it (a clear start-up error
    rather than a policy fed the wrong vector).
    """
    try:
        from rl2_controller.policy import DeployedPolicy, PolicyLoadError
    except ImportError as exc:
        raise DeploymentError(f"rl2_controller.policy unavailable: {exc}") from exc
    target = Path(path) if path else default_policy_path()
    try:
        policy = DeployedPolicy.load(target, backend)
    except PolicyLoadError as exc:
        raise DeploymentError(f"policy {target}: {exc}") from exc
    except (OSError, ValueError, RuntimeError) as exc:
        raise DeploymentError(f"policy {target}: {type(exc).__name__}: {exc}") from exc
    meta = policy.metadata
    trained_on = meta["observation"]  # DeployedPolicy fills it in for older exports
    if observation and observation != trained_on:
        raise DeploymentError(
            f"policy {target} was trained on observation {trained_on!r}, but the node's "
            f"parameter observation is {observation!r}; set it to {trained_on!r} or leave it empty"
        )
    # DeployedPolicy.load has checked the format, joint order, obs_dim of the observation and
    # action_dim; what it does not know is this deployment's action scale, rate and pose.
    checks = {
        "action_scale": (meta.get("action_scale"), constants.ACTION_SCALE),
        "policy_dt_s": (meta.get("policy_dt_s"), constants.POLICY_DT_S),
    }
    for key, (got, want) in checks.items():
        if got != want:
            raise DeploymentError(f"policy {target} is incompatible: {key} = {got}, need {want}")
    default = np.asarray(meta.get("default_joint_pos_rad", []), dtype=np.float64)
    if default.shape != (constants.NUM_JOINTS,) or not np.allclose(
        default, constants.DEFAULT_JOINT_POS_RAD
    ):
        raise DeploymentError(f"policy {target} was trained with another default pose: {default}")
    return policy
