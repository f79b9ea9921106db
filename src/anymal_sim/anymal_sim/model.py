"""Build the MuJoCo scene: the project's ANYmal C MJCF plus ground, solver options and lights.

`python -m anymal_sim.model` prints one JSON line describing the model.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from anymal_sim import constants

ROBOT_XML: Path = Path(__file__).resolve().parent / "assets" / "anymal_c.xml"


@dataclass(frozen=True)
class SolverConfig:
    """MuJoCo solver settings. Chosen for stability first, then speed (docs/DECISIONS.md)."""

    timestep_s: float = constants.PHYSICS_DT_S
    integrator: str = "implicitfast"  # Euler | implicitfast | RK4
    solver: str = "Newton"  # Newton | CG | PGS
    cone: str = "elliptic"  # elliptic | pyramidal (pyramidal diverges at low friction)
    impratio: float = 1.0
    iterations: int = 4
    ls_iterations: int = 6
    # Without a no-slip pass MuJoCo's soft friction lets a standing robot creep (feet splay at
    # ~8 mm/s on mu = 1 and the base sinks 0.12 m in 20 s); 2 passes remove the creep.
    noslip_iterations: int = 2


@dataclass(frozen=True)
class HeightField:
    """A terrain height map (m) on a regular grid centred on the world origin."""

    heights_m: np.ndarray  # (rows along y, cols along x)
    horizontal_scale_m: float

    def __post_init__(self) -> None:
        h = np.asarray(self.heights_m)
        if h.ndim != 2 or min(h.shape) < 2:
            raise ValueError(f"heights_m must be a 2-D grid of at least 2x2, got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("heights_m contains NaN or Inf")
        if not self.horizontal_scale_m > 0:
            raise ValueError(f"horizontal_scale_m must be > 0, got {self.horizontal_scale_m}")


def _enum(kind: type, prefix: str, name: str) -> int:
    try:
        return int(getattr(kind, f"{prefix}{name.upper()}"))
    except AttributeError as exc:
        raise ValueError(f"unknown MuJoCo {prefix[:-1]} {name!r}") from exc


def build_spec(
    solver: SolverConfig | None = None, terrain: HeightField | None = None
) -> mujoco.MjSpec:
    """Robot + ground as an editable MjSpec (flat plane unless a height field is given)."""
    solver = solver or SolverConfig()
    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    opt = spec.option
    opt.timestep = solver.timestep_s
    opt.integrator = _enum(mujoco.mjtIntegrator, "mjINT_", solver.integrator)
    opt.solver = _enum(mujoco.mjtSolver, "mjSOL_", solver.solver)
    opt.cone = _enum(mujoco.mjtCone, "mjCONE_", solver.cone)
    opt.impratio = solver.impratio
    opt.iterations = solver.iterations
    opt.ls_iterations = solver.ls_iterations
    opt.noslip_iterations = solver.noslip_iterations

    world = spec.worldbody
    world.add_light(pos=[0, 0, 4], dir=[0, 0, -1])
    # The ground has priority over the feet so that its friction coefficient is the one used
    # (MuJoCo otherwise takes the max of the two geoms): terrain_manager sets it per env.
    ground = dict(
        name=constants.GROUND_GEOM,
        contype=0,
        conaffinity=1,
        condim=3,
        priority=1,
        friction=[1.0, 0.005, 0.0001],
        rgba=[0.35, 0.4, 0.45, 1],
    )
    if terrain is None:
        world.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], **ground)
    else:
        h = np.asarray(terrain.heights_m, dtype=np.float64)
        lo, hi = float(h.min()), float(h.max())
        span = max(hi - lo, 1e-6)
        rows, cols = h.shape
        hf = spec.add_hfield(
            name="terrain",
            nrow=rows,
            ncol=cols,
            size=[
                0.5 * (cols - 1) * terrain.horizontal_scale_m,
                0.5 * (rows - 1) * terrain.horizontal_scale_m,
                span,
                0.1,
            ],
            userdata=((h - lo) / span).ravel().tolist(),
        )
        world.add_geom(
            type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=hf.name, pos=[0, 0, lo], **ground
        )
    return spec


def build_model(
    solver: SolverConfig | None = None, terrain: HeightField | None = None
) -> mujoco.MjModel:
    """Compile the scene. Height field data are copied in after compilation (exact values)."""
    spec = build_spec(solver, terrain)
    model = spec.compile()
    if terrain is not None:
        h = np.asarray(terrain.heights_m, dtype=np.float64)
        lo, span = float(h.min()), max(float(h.max() - h.min()), 1e-6)
        model.hfield_data[:] = ((h - lo) / span).ravel().astype(np.float32)
    return model


def set_actuator_mode(model: mujoco.MjModel, kp: float | None, kd: float | None) -> None:
    """Torque mode (kp is None: ctrl = torque) or MuJoCo-side PD (ctrl = joint target, rad).

    Running the ideal PD inside MuJoCo lets one rollout call advance all 4 physics substeps.
    """
    model.actuator_gainprm[:] = 0.0
    model.actuator_biasprm[:] = 0.0
    if kp is None:
        model.actuator_gainprm[:, 0] = 1.0
    else:
        model.actuator_gainprm[:, 0] = kp
        model.actuator_biasprm[:, 1] = -kp
        model.actuator_biasprm[:, 2] = -(kd or 0.0)


def describe(model: mujoco.MjModel) -> dict:
    """A JSON-able summary used by `python -m anymal_sim.model` and the tests."""
    joints = [
        model.joint(i).name
        for i in range(model.njnt)
        if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    foot = model.geom(constants.FOOT_NAMES[0])
    return {
        "model": "anymal_c",
        "total_mass_kg": round(float(np.sum(model.body_mass)), 4),
        "num_bodies": int(model.nbody - 1),
        "joint_names": joints,
        "foot_radius_m": float(foot.size[0]),
        "timestep_s": float(model.opt.timestep),
        "num_geoms": int(model.ngeom),
        "nq": int(model.nq),
        "nv": int(model.nv),
    }


def main() -> None:
    print(json.dumps(describe(build_model())))


if __name__ == "__main__":
    main()
