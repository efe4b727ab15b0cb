# Simulator-internal: the class of every instance id in the segmentation image. Only the
# simulated auto-labeller consumes it (a real robot has no such topic; a real labeller
# publishes Detections directly). Parallel arrays.
std_msgs/Header header
int32[] ids
string[] categories
string[] color_names
