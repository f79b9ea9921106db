"""The PPO-Sensor height scan: 17 x 11 points at 0.1 m around the base, following its yaw.

Value per point = base height - ground height - 0.5 m, clipped to [-1, 1] (IsaacLab
`height_scan`). Ground heights come straight from the terrain's height map by bilinear
interpolation: one vectorized lookup for all envs x 187 points, no ray casts.
"""

from __future__ import annotations

import numpy as np

from terrain_manager.terrain import Terrain

SCAN_X_M: np.ndarray = np.round(np.arange(-0.8, 0.8 + 1e-9, 0.1), 10)  # 17 values
SCAN_Y_M: np.ndarray = np.round(np.arange(-0.5, 0.5 + 1e-9, 0.1), 10)  # 11 values
# y-major flattening (IsaacLab meshgrid "xy"): 11 rows of 17 consecutive x samples.
_GX, _GY = np.meshgrid(SCAN_X_M, SCAN_Y_M, indexing="xy")
SCAN_POINTS_B: np.ndarray = np.stack([_GX.ravel(), _GY.ravel()], axis=1)  # (187, 2)
NUM_SCAN_POINTS: int = SCAN_POINTS_B.shape[0]
SCAN_OFFSET_M: float = 0.5


def scan_points_w(base_pos_w: np.ndarray, yaw_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World x and y, each (N, 187), of the scan points of bases at `base_pos_w`, heading `yaw`."""
    c, s = np.cos(yaw_rad)[:, None], np.sin(yaw_rad)[:, None]
    px, py = SCAN_POINTS_B[:, 0], SCAN_POINTS_B[:, 1]
    x = base_pos_w[:, 0:1] + (c * px - s * py)
    y = base_pos_w[:, 1:2] + (s * px + c * py)
    return x, y


def height_scan(
    terrain: Terrain | None, base_pos_w: np.ndarray, yaw_rad: np.ndarray
) -> np.ndarray:
    """(N, 187) clipped scan; `terrain` None means the flat plane z = 0."""
    base_z = base_pos_w[:, 2:3] - SCAN_OFFSET_M
    if terrain is None:
        return np.repeat(np.minimum(np.maximum(base_z, -1.0), 1.0), NUM_SCAN_POINTS, axis=1)
    x, y = scan_points_w(base_pos_w, yaw_rad)
    return np.minimum(np.maximum(base_z - terrain.height_at(x, y), -1.0), 1.0)
