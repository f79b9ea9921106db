"""One place that turns an actuator name into a model: the node, training and sim2sim use it.

ideal_pd   IdealPD (Kp 80, Kd 2, +-80 N m). The training env runs its gains inside MuJoCo's
step; `explicit_pd=True` gives per-step explicit torques, as the ROS node applies
them (sim2sim compares both).
learned    the learned actuator net (shipped weights, or `weights`)
sea        the ground-truth series-elastic drive model ("hardware mode")
"""

from __future__ import annotations

from actuator_net.base import Actuator
from actuator_net.ideal_pd import IdealPD

MODELS = ("learned", "ideal_pd", "sea")


class ActuatorLoadError(RuntimeError):
    """The actuator cannot be built: unknown name, net unavailable, weights missing or corrupt."""


def make_actuator(
    name: str,
    num_envs: int,
    *,
    weights: str | None = None,
    explicit_pd: bool = False,
    device: str | None = None,
    error: type[Exception] = ActuatorLoadError,
) -> Actuator:
    """The actuator model `name` for `num_envs` robots.

    Args:
        name: one of MODELS.
        num_envs: robots the model steps at once (its per-joint history is per robot).
        weights: learned-net weights file (default: the shipped ones).
        explicit_pd: ideal_pd only: no MuJoCo-internal PD, torques computed every step.
        device: learned only: a torch device for a device-resident env (tensors in and out,
            `DeviceLearnedActuator`); None: numpy in and out.
        error: the exception type raised with the one-line reason (the node's StartupError,
            a CLI's SystemExit).

    """
    if name == "ideal_pd":
        pd = IdealPD()
        if explicit_pd:
            pd.mujoco_pd_gains = None
        return pd
    if name == "sea":
        from actuator_net.sea import SeaActuator

        return SeaActuator(num_envs)
    if name != "learned":
        raise error(f"model must be one of {MODELS}, got {name!r}")
    try:
        from actuator_net.net import DeviceLearnedActuator, LearnedActuator
    except ImportError as exc:
        raise error(f"learned actuator net unavailable: {exc}") from exc
    try:
        if device is not None:
            return DeviceLearnedActuator(num_envs, device, weights=weights)
        return LearnedActuator(num_envs, weights=weights)
    except FileNotFoundError as exc:
        raise error(f"actuator weights not found: {exc.filename or exc}") from exc
    except (OSError, ValueError, KeyError, EOFError) as exc:
        raise error(
            f"actuator weights {weights or '(default)'} are corrupt or incompatible: "
            f"{type(exc).__name__}: {exc}"
        ) from exc
