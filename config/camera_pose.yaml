# Parameters of the camera_pose node: camera/pose and pose (in map_frame) for each depth
# frame, from odometry (and a localiser), interpolated at the frame's stamp. The camera's
# mounting on the base is the robot.* parameters (oval_ros/robot.py; a real robot sets them
# for every node in config/real_robot.yaml). docs/camera_pose.md describes the node.
/**:
  ros__parameters:
    # --- read-only (fixed at start: each description says why) ---
    source: odometry             # odometry: map = odom; localisation: + localisation_pose fixes
    stamp_source: camera_info    # whose stamps are the depth frames': camera_info or depth
    map_frame: map               # frame of the published poses and of localisation_pose
    odom_frame: odom             # header.frame_id odometry must have (REP 105)
    base_frame: base_link        # child_frame_id odometry must have; TF base frame
    camera_frame: camera_color_optical_frame  # optical frame looked up in TF (use_tf only)
    odom_buffer: 500             # odometry samples kept (10 s at 50 Hz)
    wait_timeout: 0.1            # a frame ahead of the odometry waits this long (s)
    max_future_stamp: 2.0        # inputs further ahead of the node's clock are refused (s)
    reliable_sensors: false      # true: odom and the stamps received reliably
    use_tf: false                # true: poses from TF (needs tf2_ros, a real Jazzy install)
    # --- settable at runtime (validated), applied from the next input ---
    max_odom_gap: 0.5            # no interpolation across a longer odometry gap (s)
    max_extrapolation: 0.05      # furthest a frame is extrapolated past the odometry (s)
    max_backwards_stamp: 1.0     # odometry further back than the newest = restart (s)
    pending_corrections: 10      # localiser poses waiting for odometry
    max_pending: 10              # frames waiting for odometry at most
