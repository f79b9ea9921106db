"""terrain_manager: friction conditions, schedules and terrain generators (ROS-free core)."""
