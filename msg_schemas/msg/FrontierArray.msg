std_msgs/Header header
Frontier[] frontiers
