"""Thin rclpy wrappers around :mod:`amphibious_planner.core`."""
