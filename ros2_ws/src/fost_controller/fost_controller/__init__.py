"""FOSTFPID, FOFPID and IOSTFPID controllers for the three-link arm, and their ROS 2 node."""
