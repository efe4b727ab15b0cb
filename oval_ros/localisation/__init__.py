"""Where the robot and its camera are at a given stamp, from odometry and a localiser (no ROS)."""
