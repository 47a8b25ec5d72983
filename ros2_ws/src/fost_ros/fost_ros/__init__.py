"""rclpy plumbing shared by the FOST nodes (one concern a module; see docs/design.md)."""
