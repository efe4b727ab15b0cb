# One instance in the open-semantic object memory {S, I, X, H, C}.
uint64 id
# S: normalised open-vocabulary label.
string label
# X: 3-D position of the box centre in the map frame (metres).
geometry_msgs/Point position
# C: confidence exp(-sigma * |p_bar - p_c| * D / A_b), in (0, 1].
float64 confidence
# H: HSV histogram of the frame, normalised to sum 1 (bins flattened h-major).
float32[] histogram
uint32[3] histogram_bins
# I: number of image crops held in the buffer (the crops stay in the memory node).
uint32 crop_count
uint32 observations
builtin_interfaces/Time first_seen
builtin_interfaces/Time last_seen
# Scene/floor group the entry belongs to.
string scene_key
