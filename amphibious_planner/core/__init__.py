"""
Pure numpy/scipy planning core: no rclpy, no message types.

Everything a node computes is reachable from here, so the offline tools, the benchmarks
and the ROS nodes run the same code.
"""
