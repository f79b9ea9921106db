"""`ros2 launch anymal_bringup slip_test.launch.py`: the slip test's four nodes on a full ROS.

Plus `anymal_state_publisher` (robot_description, /tf, /tf_static: the robot in RViz and
Foxglove live) unless `state_publisher:=false`.

The nodes, executables and parameter files come from `anymal_bringup.launcher.node_descriptions`
(the PyPI launcher's own NODES and config YAMLs), so both ways start the same graph. The sim
autostarts (its YAML default); record with `ros2 bag record -a`, score with `anymal_analyze`.
Launch arguments set the common overrides; `friction` stays a string (FI values look numeric).
`launch` and `launch_ros` are imported inside the function: they exist only on a full ROS
install, and the test suite reads this file without them.
"""

from anymal_bringup.launcher import node_descriptions, state_publisher_description

ARGUMENTS = {  # launch argument -> (package, parameter, default, description)
    "friction": ("terrain_manager", "condition", "RI", "0.0|0.1|0.5|1.0|RR|RI|schedule.yaml"),
    "seed": ("terrain_manager", "seed", "0", "RR/RI seed"),
    "duration": ("anymal_sim", "duration_s", "30.0", "sim seconds"),
    "policy": ("rl2_controller", "policy_path", "", "policy dir or .pt (empty: shipped)"),
}
STRING_ARGUMENTS = ("friction", "policy")
# robot_description and /tf for RViz / Foxglove (a full ROS install has tf2_msgs)
VIEWER_ARGUMENT = ("state_publisher", "true", "also start anymal_state_publisher (true|false)")


def generate_launch_description():  # -> launch.LaunchDescription (imported late)
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
    from launch_ros.parameter_descriptions import ParameterValue

    overrides: dict[str, dict[str, object]] = {}
    for arg, (package, param, _default, _help) in ARGUMENTS.items():
        value = LaunchConfiguration(arg)
        typed = ParameterValue(value, value_type=str) if arg in STRING_ARGUMENTS else value
        overrides.setdefault(package, {})[param] = typed
    actions = [
        DeclareLaunchArgument(arg, default_value=default, description=text)
        for arg, (_pkg, _param, default, text) in ARGUMENTS.items()
    ]
    actions += [Node(**d, output="screen") for d in node_descriptions(overrides)]
    viewer, default, text = VIEWER_ARGUMENT
    actions.append(DeclareLaunchArgument(viewer, default_value=default, description=text))
    actions.append(
        Node(**state_publisher_description(), output="screen",
             condition=IfCondition(LaunchConfiguration(viewer)))
    )  # fmt: skip
    return LaunchDescription(actions)
