"""ROS 2 node adapters: thin wrappers of the core modules (the only code here that uses ROS)."""
