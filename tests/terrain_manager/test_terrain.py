import dataclasses

import mujoco
import numpy as np
import pytest

from anymal_sim.model import build_model
from terrain_manager.height_scan import NUM_SCAN_POINTS, SCAN_POINTS_B, height_scan
from terrain_manager.terrain import (
    HORIZONTAL_SCALE_M,
    TERRAIN_TYPES,
    Terrain,
    TerrainConfig,
    build_terrain,
    generate_tile,
)
from training.task.locomotion_env import EnvConfig, LocomotionEnv, PushConfig


def _centre(tile: np.ndarray, half_m: float) -> np.ndarray:
    n = tile.shape[0]
    c = (np.arange(n) - (n - 1) / 2) * HORIZONTAL_SCALE_M
    inside = np.abs(c) <= half_m + 1e-9
    return tile[np.ix_(inside, inside)]


@pytest.mark.parametrize("d", [0.0, 0.5, 1.0])
def test_boxes_have_the_requested_height_range_and_a_flat_platform(d):
    tile = generate_tile("boxes", d, seed=1)
    h = 0.05 + 0.15 * d
    assert tile.min() >= -h - 1e-12 and tile.max() <= h + 1e-12
    assert tile.max() - tile.min() > h  # cells really vary
    np.testing.assert_allclose(_centre(tile, 1.0), h)


def test_random_rough_heights_are_on_the_002_m_grid_between_002_and_010():
    tile = generate_tile("random_rough", 0.5, seed=2)
    assert tile.min() >= 0.02 - 1e-12 and tile.max() <= 0.10 + 1e-12
    np.testing.assert_allclose(np.round(tile / 0.02), tile / 0.02, atol=1e-9)
    assert len(np.unique(np.round(tile, 6))) == 5


@pytest.mark.parametrize("kind,sign", [("pyramid_slope", 1.0), ("pyramid_slope_inv", -1.0)])
def test_pyramid_slopes_rise_at_04_d_to_a_flat_platform(kind, sign):
    d = 1.0
    tile = generate_tile(kind, d, seed=0)
    top = sign * 0.4 * d * (8.0 / 2 - 2.0 / 2)  # rise over the sloped run of 3 m
    np.testing.assert_allclose(_centre(tile, 1.0), top, atol=1e-9)
    assert np.isclose(tile[0, 0], 0.0) and np.isclose(tile[0, 40], 0.0)
    # Rise over run along the centre line is 0.4 d.
    n = tile.shape[0]
    row = tile[(n - 1) // 2]
    np.testing.assert_allclose(np.diff(row[5:25]) / HORIZONTAL_SCALE_M, sign * 0.4 * d, atol=1e-9)


@pytest.mark.parametrize("kind", TERRAIN_TYPES)
def test_terrain_seeds_reproduce_the_same_field(kind):
    np.testing.assert_array_equal(generate_tile(kind, 0.7, 5), generate_tile(kind, 0.7, 5))


def test_different_seeds_give_different_boxes():
    assert not np.array_equal(generate_tile("boxes", 0.7, 5), generate_tile("boxes", 0.7, 6))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kind": "lava"},
        {"max_difficulty": 1.5},
        {"max_difficulty": -0.1},
        {"tile_size_m": -8.0},
        {"num_levels": 0},
        {"border_m": -1.0},
    ],
)
def test_bad_terrain_parameters_raise_clear_errors(kwargs):
    with pytest.raises(ValueError):
        TerrainConfig(**kwargs)


def test_difficulty_outside_0_1_is_rejected_by_every_generator():
    for kind in TERRAIN_TYPES:
        with pytest.raises(ValueError, match="difficulty"):
            generate_tile(kind, 1.2, 0)


def test_height_scan_of_flat_plane_at_known_height_is_analytic():
    plane = Terrain(np.full((101, 101), 0.3), 0.1, np.zeros((1, 1, 3)), ("flat",), np.zeros(1))
    base = np.array([[0.5, -0.2, 0.9], [1.0, 1.0, 3.0]])
    scan = height_scan(plane, base, np.array([0.3, -1.0]))
    assert scan.shape == (2, NUM_SCAN_POINTS) == (2, 187)
    np.testing.assert_allclose(scan[0], 0.9 - 0.3 - 0.5)
    np.testing.assert_allclose(scan[1], 1.0)  # clipped


def test_height_scan_sees_a_single_box_where_it_is_in_the_yaw_aligned_grid():
    h = np.zeros((201, 201))
    # A 0.4 x 0.4 m box of height 0.2 m centred at world (0.5, 0.0).
    xs = (np.arange(201) - 100) * 0.1
    in_x = np.abs(xs - 0.5) <= 0.2 + 1e-9
    in_y = np.abs(xs) <= 0.2 + 1e-9
    h[np.ix_(in_y, in_x)] = 0.2
    terrain = Terrain(h, 0.1, np.zeros((1, 1, 3)), ("box",), np.zeros(1))
    # Base at the origin facing +y (yaw 90 deg): the box lies to its right, at body y = -0.5.
    scan = height_scan(terrain, np.array([[0.0, 0.0, 0.6]]), np.array([np.pi / 2]))[0]
    px, py = SCAN_POINTS_B[:, 0], SCAN_POINTS_B[:, 1]
    wx, wy = -py, px  # body -> world for yaw 90 deg
    inside = (np.abs(wx - 0.5) < 0.15) & (np.abs(wy) < 0.15)
    outside = (np.abs(wx - 0.5) > 0.35) | (np.abs(wy) > 0.35)
    np.testing.assert_allclose(scan[inside], 0.6 - 0.2 - 0.5, atol=1e-9)
    np.testing.assert_allclose(scan[outside], 0.6 - 0.0 - 0.5, atol=1e-9)
    assert inside.sum() == 6  # body y in {-0.4, -0.5} x body x in {-0.1, 0, 0.1}


def test_mixed_terrain_has_levels_by_types_origins_on_platforms():
    t = build_terrain(TerrainConfig(num_levels=3))
    assert t.origins_w.shape == (3, 4, 3)
    z = t.height_at(t.origins_w[..., 0], t.origins_w[..., 1])
    np.testing.assert_allclose(z, t.origins_w[..., 2], atol=1e-9)


@pytest.mark.parametrize("kind", TERRAIN_TYPES)
def test_robot_spawns_on_the_platform_without_interpenetration(kind):
    cfg = EnvConfig(
        terrain=TerrainConfig(kind=kind, num_levels=2, max_init_level=1, tile_size_m=4.0),
        reset_randomization=None,
        push=PushConfig(enabled=False),
        nthread=1,
    )
    env = LocomotionEnv(cfg, num_envs=2, seed=0)
    env.reset()
    w = env.world
    clearance = w.base_pos_w[:, 2] - env.placement.origin_w[:, 2]
    np.testing.assert_allclose(clearance, 0.6, atol=1e-9)
    for _ in range(50):  # 1 s standing with the PD holding the default pose
        env.step(np.zeros((2, 12)))
    stand = w.base_pos_w[:, 2] - env.placement.origin_w[:, 2]
    assert np.all((stand > 0.42) & (stand < 0.62)), stand
    assert not w.illegal_contact.any()


def test_sensor_env_observation_has_235_dims_and_reads_the_ground():
    cfg = dataclasses.replace(
        EnvConfig(),
        height_scan=True,
        observation_noise=False,
        reset_randomization=None,
        push=PushConfig(enabled=False),
        nthread=1,
    )
    env = LocomotionEnv(cfg, num_envs=2, seed=0)
    obs = env.reset()
    assert obs.shape == (2, 235)
    np.testing.assert_allclose(obs[:, 48:], 0.6 - 0.5, atol=1e-6)


def test_default_border_leaves_20_m_of_flat_ground_around_the_tiles():
    t = build_terrain(TerrainConfig(num_levels=2, tile_size_m=4.0))
    half_x, half_y = t.half_extent_m
    assert half_x == pytest.approx(4 * 4.0 / 2 + 20.0) and half_y == pytest.approx(4.0 + 20.0)
    border_cells = int(20.0 / t.horizontal_scale_m)
    assert np.all(t.heights_m[:border_cells] == 0.0)
    assert np.all(t.heights_m[:, -border_cells:] == 0.0)


def test_leaving_the_height_field_ends_the_episode_as_a_time_out_not_a_fall():
    cfg = EnvConfig(
        terrain=TerrainConfig(kind="random_rough", num_levels=1, tile_size_m=4.0, border_m=4.0),
        reset_randomization=None,
        push=PushConfig(enabled=False),
        nthread=1,
    )
    env = LocomotionEnv(cfg, num_envs=2, seed=0)
    env.reset()
    half_x, _ = env.terrain.half_extent_m
    pos = env.world.base_pos_w.copy()
    pos[1, 0] = half_x - 2.0  # inside the 3 m margin, on the flat border
    env.world.reset(np.array([1]), base_pos=pos[1:])
    _, _, terminated, truncated, info = env.step(np.zeros((2, 12)))
    assert truncated.tolist() == [False, True] and not terminated.any()
    assert info["episode"]["env_ids"].tolist() == [1]
    assert not info["episode"]["fell"].any()
    assert env.out_of_bounds_count == 1


def _curriculum_env(num_envs: int, max_init_level: int) -> LocomotionEnv:
    cfg = EnvConfig(
        terrain=TerrainConfig(num_levels=3, max_init_level=max_init_level, tile_size_m=4.0,
                              border_m=4.0),
        reset_randomization=None,
        push=PushConfig(enabled=False),
        nthread=1,
    )  # fmt: skip
    return LocomotionEnv(cfg, num_envs=num_envs, seed=0)


def test_the_first_reset_places_robots_without_moving_their_curriculum_level():
    env = _curriculum_env(num_envs=8, max_init_level=0)
    env.reset()  # no episode has been walked yet: nothing to promote
    assert env.placement.level.tolist() == [0] * 8
    np.testing.assert_allclose(
        env.world.base_pos_w[:, :2], env.placement.origin_w[:, :2], atol=1e-9
    )


def test_curriculum_moves_up_after_walking_off_the_tile_and_down_after_walking_little():
    env = _curriculum_env(num_envs=2, max_init_level=1)
    env.set_terrain_levels(np.array([1, 1]))
    env.reset()
    pos = env.world.base_pos_w.copy()
    pos[0, 0] += 2.5  # past the edge of its 4 m tile
    env.world.reset(np.array([0]), base_pos=pos[:1])
    env.commands.command[1] = [1.0, 0.0, 0.0]  # 20 m commanded, ~0 m walked
    env.episode_step[:] = env.max_episode_steps - 1
    env.step(np.zeros((2, 12)))  # both episodes time out and reset
    assert env.placement.level.tolist() == [2, 0]
    origins = env.terrain.origins_w[[2, 0], env.placement.type]
    np.testing.assert_allclose(env.placement.origin_w, origins)


def test_terrain_levels_outside_the_grid_are_refused():
    env = _curriculum_env(num_envs=2, max_init_level=0)
    with pytest.raises(ValueError, match="terrain levels"):
        env.set_terrain_levels(np.array([0, 3]))
    with pytest.raises(ValueError, match="terrain levels"):
        env.set_terrain_levels(np.array([0, 1, 2]))


def test_simulated_height_field_is_the_ground_the_height_scan_reads():
    """Ray casts onto MuJoCo's compiled height field hit the heights `height_at` returns.

    At grid vertices both are exact, so this pins the row/column order (rows along y), the centring
    and the height offset; an asymmetric mixed terrain catches a transpose or a flipped axis.
    """
    t = build_terrain(TerrainConfig(kind="mixed", num_levels=2, tile_size_m=4.0, border_m=1.0))
    m = build_model(terrain=t)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    hfield_geom = int(np.flatnonzero(m.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD)[0])
    rows, cols = t.heights_m.shape
    rng = np.random.default_rng(0)
    r, c = rng.integers(1, rows - 1, 300), rng.integers(1, cols - 1, 300)
    x = (c - (cols - 1) / 2) * t.horizontal_scale_m
    y = (r - (rows - 1) / 2) * t.horizontal_scale_m
    down = np.array([0.0, 0.0, -1.0])
    hit = np.array(
        [
            10.0 - mujoco.mj_rayHfield(m, d, hfield_geom, np.array([a, b, 10.0]), down)
            for a, b in zip(x, y)
        ]
    )
    assert np.ptp(t.heights_m[r, c]) > 0.1  # the sample covers real relief
    np.testing.assert_allclose(hit, t.heights_m[r, c], atol=1e-5)
    np.testing.assert_allclose(t.height_at(x, y), t.heights_m[r, c], atol=1e-9)
