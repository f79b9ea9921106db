"""anymal_bringup: launcher of the node graph, slip-test scenarios and bag analysis."""
