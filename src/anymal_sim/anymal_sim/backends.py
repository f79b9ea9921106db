"""Which physics steps the robots: C MuJoCo (`BatchWorld`, default) or MuJoCo Warp (`WarpWorld`).

Both have the same interface and readings (anymal_sim.world_readings), so an env built on
`make_world` does not know which one it steps.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from anymal_sim.batch_world import BatchWorld
from anymal_sim.model import HeightField, SolverConfig

if TYPE_CHECKING:
    from anymal_sim.warp_world import WarpWorld


def make_world(
    backend: str,
    num_envs: int,
    device: str = "cpu",
    nthread: int | None = None,
    solver: SolverConfig | None = None,
    terrain: HeightField | None = None,
    arrays: str = "numpy",
) -> BatchWorld | WarpWorld:
    """`backend` "mujoco" (C MuJoCo threads; `device` must be cpu) or "warp" (on `device`,
    readings as host numpy arrays or, `arrays="torch"`, as tensors on the device).
    """
    if backend == "warp":
        from anymal_sim.warp_world import WarpWorld  # the gpu extra: imported only when asked

        return WarpWorld(num_envs, device, solver=solver, terrain=terrain, arrays=arrays)
    if arrays != "numpy":
        raise ValueError(f"the mujoco backend reads numpy arrays, not {arrays!r}")
    if backend != "mujoco":
        raise ValueError(f"backend must be 'mujoco' or 'warp', got {backend!r}")
    return BatchWorld(num_envs, nthread=nthread, solver=solver, terrain=terrain)
