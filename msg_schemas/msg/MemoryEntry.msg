# One instance in the open-semantic object memory {S, I, X, H, C}.
uint64 id
# S: the top label of the entry's evidence (normalised; "" when all of it was rejected).
string label
# Every label the object was seen with and its evidence weight (sum of score * max(C, 0.05)),
# first seen first. Labels are evidence, not the key: queries rank by their share.
string[] labels
float64[] label_weights
# Goals that failed verification at this entry (their labels' evidence was discounted).
uint32 rejections
# X: 3-D position of the object (evidence-weighted mean of its views' depth-point medians),
# map frame, metres.
geometry_msgs/Point position
# Object size (m): the larger of its horizontal diagonal and its height (0 = unknown).
float64 extent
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
