"""Generic ROS helpers every node (the robot's and the simulator's) builds on."""
