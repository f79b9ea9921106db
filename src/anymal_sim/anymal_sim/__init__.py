"""anymal_sim: MuJoCo model of ANYmal C, batched world stepping and sensors (ROS-free core)."""
