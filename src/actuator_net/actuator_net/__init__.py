"""actuator_net: joint-target-to-torque models of ANYdrive (ROS-free core) and its node."""
