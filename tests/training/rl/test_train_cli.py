import pytest

from training.evaluation.tables import algo_name
from training.train import _cli_overrides, build_config, model_architecture, parse_args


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


def test_ppo_sensor_is_the_ppo_network_on_the_height_scan_observation():
    a = parse_args(["--algo", "ppo-sensor", "--terrain", "mixed"])
    cfg = build_config(model_architecture(a.algo), None, _cli_overrides(a))
    assert cfg.model.architecture == "ppo" and cfg.env.height_scan
    assert cfg.env.terrain.kind == "mixed"


def test_evaluation_names_a_height_scan_ppo_run_ppo_sensor():
    data = {"metadata": {"algo": "ppo"}, "train_config": {"env": {"height_scan": True}}}
    assert algo_name(data) == "ppo-sensor"
    data["train_config"]["env"]["height_scan"] = False
    assert algo_name(data) == "ppo"
