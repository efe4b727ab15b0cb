# Parameters of the base_controller node (discrete actions on a cmd_vel / odom base).
# The robot's geometry, camera and motion limits are robot.* (oval_ros/robot.py; defaults:
# the simulator's robot, sim_bridge in cmd_vel mode); a real base sets them for every node
# in a /**: section (config/real_robot.yaml). near_range defaults to robot.sensor.depth_min.
/**:
  ros__parameters:
    # --- read-only (fixed at start: each description says why) ---
    control_rate: 20.0           # cmd_vel rate while an action runs (Hz)
    max_future_stamp: 2.0        # odom / depth further ahead of the node clock: refused (s)
    max_backwards_stamp: 1.0     # odom further back than the newest = driver restart (s)
    odom_frame: odom             # frame follow_path goals must be in (REP 105)
    # --- settable at runtime (validated), applied from the next action ---
    position_tolerance: 0.02     # forward step done this close (m)
    yaw_tolerance: 0.035         # turn done this close (rad, 2 deg)
    action_timeout: 10.0         # an action running longer fails (s)
    odom_timeout: 0.5            # older odometry stops the action (s)
    safety_distance: 0.30        # forward stops when the gap ahead of the front is smaller (m)
    forward_step: 0.25           # MOVE_FORWARD length (m), as the simulator
    turn_step_deg: 30.0          # TURN_LEFT / TURN_RIGHT angle (deg), as the simulator
    approach_gain: 2.0           # proportional slope near a target (1/s)
    heading_gain: 1.5            # heading hold during MOVE_FORWARD (1/s)
    min_linear_speed: 0.03       # slowest forward command outside the dead band (m/s)
    min_angular_speed: 0.1       # slowest yaw-rate command outside the dead band (rad/s)
    rest_linear_speed: 0.01      # at rest below this measured speed (m/s)
    rest_angular_speed: 0.03     # at rest below this measured yaw rate (rad/s)
    stall_time: 2.0              # no progress this long while driving = blocked (s)
    # --- settable at runtime (validated), applied from the next depth frame ---
    lateral_margin: 0.05         # corridor half-width beyond the radius (m)
    floor_margin: 0.05           # lower points are floor (m)
    depth_stride: 4              # use every n-th depth row and column
    # --- settable at runtime (validated), applied at once ---
    depth_timeout: 0.5           # older depth leaves the clearance unknown: no forward (s)
    settle_timeout: 2.0          # the base must be at rest this long after stopping (s)
    frame_timeout: 2.0           # wait for a depth frame taken after rest (s)
    # --- follow_path (the continuous mode; safety_distance above applies too) ---
    follow_feedback_period: 0.2      # feedback at most this often (s; applied at once)
    # applied from the next goal:
    follow_lookahead_time: 1.0       # lookahead = speed times this (s)
    follow_min_lookahead: 0.3        # shortest lookahead (m)
    follow_max_lookahead: 0.9        # longest lookahead (m)
    follow_regulated_min_radius: 0.9 # tighter arcs slow the base in proportion (m)
    follow_approach_distance: 0.5    # the speed scales down this close to the end (m)
    follow_min_approach_speed: 0.05  # slowest approach speed (m/s)
    follow_goal_tolerance: 0.15      # the path ends this close to its last point (m)
    follow_yaw_tolerance: 0.05       # the spin ends this close to its angle (rad)
    follow_rotate_threshold_deg: 60.0 # heading error to the carrot above this: turn in place (deg)
    follow_rotate_gain: 2.0          # yaw rate per radian of error turning in place (1/s)
    follow_min_angular_speed: 0.1    # slowest yaw rate turning in place (rad/s)
    follow_blocked_time: 1.0         # standing this long before an obstacle = blocked (s)
    follow_stall_time: 3.0           # no motion this long although driving = blocked (s)
    follow_stall_distance: 0.05      # motion that resets the stall timer (m)
    follow_stall_angle: 0.1          # turn that resets the stall timer (rad)
    follow_goal_timeout: 0.0         # a goal running longer ends TIMEOUT (s; 0 = none)
