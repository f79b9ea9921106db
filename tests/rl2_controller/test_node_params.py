"""The controller's parameter table: defaults that other packages derive names from."""

from rl2_controller.node_params import CONTROLLER_PARAMS, cmd_limits_ok, resolved_topic


def test_private_topic_resolves_under_the_controller_node_name():
    assert resolved_topic("hidden_topic") == "/rl2_controller/hidden_state"
    assert resolved_topic("ground_estimate_topic") == "/rl2_controller/ground_estimate"


def test_relative_topic_resolves_in_the_root_namespace():
    assert resolved_topic("joint_targets_topic") == "/joint_targets"


def test_cmd_limits_need_three_non_negative_values():
    assert cmd_limits_ok(CONTROLLER_PARAMS["cmd_limits"][0]) is None
    assert cmd_limits_ok([1.0, 1.0]) is not None
    assert cmd_limits_ok([1.0, -0.1, 1.0]) is not None
