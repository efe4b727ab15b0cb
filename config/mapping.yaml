# Parameters of the mapping node (obstacle grid, explored area, frontiers).
# The robot (radius, camera height, sensor range) is robot.* (oval_ros/robot.py, set for
# every node in a /**: section, as config/real_robot.yaml does); min_depth / max_depth
# (depth used for mapping; runtime, from the next frame) default to
# robot.sensor.depth_min / depth_max.
/**:
  ros__parameters:
    # --- read-only (fixed at start: each description says why) ---
    resolution: 0.05                  # cell size (m)
    inflation_margin: 0.0             # obstacles inflated by robot.radius + this (m)
    max_map_extent: 250.0             # largest map side; frames growing it further refused (m)
    map_frame: map                # frame of the published map
    reliable_sensors: false   # true: reliable sensor subscriptions (reproducible runs)
    max_future_stamp: 2.0             # frames further ahead of the node clock are refused (s)
    max_backwards_stamp: 1.0          # further back than the newest frame = restart: resync (s)
    sync_slop: 0.03                   # info/pose matched to the depth frame within this (s)
    map_dir: ""                       # map/save, map/load confined here ("" = $ROS_HOME/oval/maps)
    # --- settable at runtime (validated), applied from the next frame ---
    obstacle_min_height: 0.10         # obstacle height band above the floor (m)
    obstacle_max_height: 1.5
    pixel_stride: 2                   # use every n-th pixel row and column
    speck_max_area: 0.1               # enclosed unexplored blobs absorbed (m^2)
    frontier_dbscan_eps: 0.15         # DBSCAN eps (m)
    frontier_dbscan_min_samples: 3  # DBSCAN min_samples
    frontier_min_cluster_cells: 8     # smaller frontier clusters are dropped
    # --- settable at runtime (validated), applied at once ---
    max_speed: 2.0                    # faster implied motion = pose jump, dropped (m/s)
    jump_slack: 0.3                   # always-accepted motion between frames (m)
    max_map_cells: 4096               # the next map/load refuses images with more pixels per side
