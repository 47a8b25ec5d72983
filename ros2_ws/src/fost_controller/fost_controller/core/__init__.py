"""Numerical core: numpy/scipy and the standard library only (never rclpy)."""
