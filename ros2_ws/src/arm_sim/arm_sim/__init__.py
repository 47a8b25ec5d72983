"""Three-link planar manipulator: plant dynamics, signal generators and their ROS 2 nodes."""
