"""anymal_ros: the rclpy plumbing every node package shares (parameters, QoS, stamps, spin,
CDR readers, start gate, health, input validation). Depends on nothing of this project.
"""
