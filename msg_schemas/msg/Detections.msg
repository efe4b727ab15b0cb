# All detections of one colour frame; header.stamp and frame_id are those of the image.
std_msgs/Header header
Detection[] detections
