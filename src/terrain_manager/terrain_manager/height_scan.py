"""The PPO-Sensor height scan: 17 x 11 points at 0.1 m around the base, following its yaw.

Value per point = base height - ground height - 0.5 m, clipped to [-1, 1] (IsaacLab
`height_scan`). Ground heights come straight from the terrain's height map by bilinear
interpolation: one vectorized lookup for all envs x 187 points, no ray casts.
"""

from __future__ import annotations

import numpy as np

from anymal_sim.array_namespace import Array, array_namespace, like, zeros
from terrain_manager.terrain import Terrain

SCAN_X_M: np.ndarray = np.round(np.arange(-0.8, 0.8 + 1e-9, 0.1), 10)  # 17 values
SCAN_Y_M: np.ndarray = np.round(np.arange(-0.5, 0.5 + 1e-9, 0.1), 10)  # 11 values
# y-major flattening (IsaacLab meshgrid "xy"): 11 rows of 17 consecutive x samples.
_GX, _GY = np.meshgrid(SCAN_X_M, SCAN_Y_M, indexing="xy")
SCAN_POINTS_B: np.ndarray = np.stack([_GX.ravel(), _GY.ravel()], axis=1)  # (187, 2)
NUM_SCAN_POINTS: int = SCAN_POINTS_B.shape[0]
SCAN_OFFSET_M: float = 0.5


def scan_points_w(base_pos_w: Array, yaw_rad: Array) -> tuple[Array, Array]:
    """World x and y, each (N, 187), of the scan points of bases at `base_pos_w`, heading `yaw`."""
    xp = array_namespace(base_pos_w, yaw_rad)
    c, s = xp.cos(yaw_rad)[:, None], xp.sin(yaw_rad)[:, None]
    points = like(SCAN_POINTS_B, base_pos_w)
    px, py = points[:, 0], points[:, 1]
    x = base_pos_w[:, 0:1] + (c * px - s * py)
    y = base_pos_w[:, 1:2] + (s * px + c * py)
    return x, y


def height_scan(terrain: Terrain | None, base_pos_w: Array, yaw_rad: Array) -> Array:
    """(N, 187) clipped scan; `terrain` None means the flat plane z = 0."""
    xp = array_namespace(base_pos_w, yaw_rad)
    base_z = base_pos_w[:, 2:3] - SCAN_OFFSET_M
    if terrain is None:
        flat = zeros((base_pos_w.shape[0], NUM_SCAN_POINTS), base_pos_w)
        return xp.clip(base_z + flat, -1.0, 1.0)
    x, y = scan_points_w(base_pos_w, yaw_rad)
    return xp.clip(base_z - terrain.height_at(x, y), -1.0, 1.0)
