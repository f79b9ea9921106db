import pytest

from training.train import _cli_overrides, build_config, parse_args


def test_terrain_flag_selects_rough_ground_in_the_env_config():
    a = parse_args(["--algo", "ppo", "--terrain", "boxes", "--friction", "1.0"])
    cfg = build_config(a.algo, None, _cli_overrides(a))
    assert cfg.env.terrain is not None and cfg.env.terrain.kind == "boxes"
    assert cfg.env.friction == "1.0"


def test_flat_terrain_flag_keeps_the_plane():
    a = parse_args(["--algo", "ppo", "--terrain", "flat"])
    assert build_config(a.algo, None, _cli_overrides(a)).env.terrain is None


def test_unknown_terrain_is_refused_by_the_cli():
    with pytest.raises(SystemExit):
        parse_args(["--terrain", "lava"])
