# One open-vocabulary detection: free-text label, detector score and pixel box.
string label
# Detector confidence in [0, 1].
float32 score
# Box in pixels of the image named by the parent header (x_offset, y_offset, width, height).
sensor_msgs/RegionOfInterest box
