# Parameters for a TurtleBot-class base (TurtleBot 4 / iRobot Create 3 with an OAK-D Pro):
# a driver that takes cmd_vel and publishes odom, an RGB-D camera, a localiser (map frame).
# Pass this file to every node: `--ros-args --params-file config/real_robot.yaml` (each node
# reads /**: and its own section); anything not set here keeps the node's default
# (config/<node>.yaml).
# Geometry is from turtlebot4_description (standard model); check yours with
# `ros2 run tf2_ros tf2_echo base_link oakd_rgb_camera_optical_frame`.
# test/test_real_base.py checks that every key here is a parameter its node declares.
# The robot itself, once for every node (oval_ros/robot.py: RobotDescription):
/**:
  ros__parameters:
    robot:
      radius: 0.18               # m; Create 3 is 342 mm across (0.171 m) plus 1 cm
      height: 0.36               # m; TurtleBot 4 standard is 341.5 mm tall
      camera:
        height: 0.244            # m; OAK-D Pro optical centre above the floor (base_link)
        x: -0.06                 # m; the OAK-D sits ~6 cm behind the base centre (bracket
                                 # -0.118 + camera 0.058 on shell_link); smaller = safer
        tilt_deg: 0.0            # deg; the OAK-D Pro looks straight ahead
      limits:
        max_linear_speed: 0.25   # m/s; Create 3 drives up to 0.306 m/s, keep a margin
        max_angular_speed: 1.0   # rad/s; Create 3 turns up to ~1.9 rad/s
        linear_accel: 0.5        # m/s^2; gentle, so the camera does not shake
        angular_accel: 2.0       # rad/s^2

/**/base_controller:
  ros__parameters:
    position_tolerance: 0.02     # m; a forward step ends within 2 cm of 0.25 m
    yaw_tolerance: 0.035         # rad (2 deg); a turn ends within 2 deg of 30 deg
    control_rate: 20.0           # Hz; about the Create 3 odom rate (check ros2 topic hz /odom)
    action_timeout: 10.0         # s; one 0.25 m step or 30 deg turn takes ~1-2 s at these limits
    odom_timeout: 0.5            # s; odometry older than this stops the action (10 periods)
    safety_distance: 0.05        # m; forward stops this short of an obstacle. At most
                                 # 0.25 - robot.radius: the agent marks an obstacle
                                 # 0.25 m ahead of the centre after a blocked move, and
                                 # a base stopping further short marks free space
    forward_step: 0.25           # m; the method's MOVE_FORWARD (the planner assumes it)
    turn_step_deg: 30.0          # deg; the method's TURN_LEFT / TURN_RIGHT
    approach_gain: 2.0           # 1/s; proportional slope near a target (no hunting)
    heading_gain: 1.5            # 1/s; heading hold while driving forward
    min_linear_speed: 0.03       # m/s; below this the Create 3 barely moves (static friction)
    min_angular_speed: 0.1       # rad/s
    rest_linear_speed: 0.01      # m/s; "at rest" below this odometry speed
    rest_angular_speed: 0.03     # rad/s
    stall_time: 2.0              # s; no progress this long (bumper, doorstep) = blocked
    lateral_margin: 0.0          # m; corridor = the robot's width: the planner keeps
                                 # robot.radius + its inflation_margin (0.22 m) from
                                 # obstacles, a wider corridor would refuse its paths
    floor_margin: 0.05           # m; stereo floor returns within 5 cm are not obstacles
    near_range: 0.0              # m; the OAK-D publishes 16UC1 with 0 = no return, never
                                 # -inf; nearer than ~0.35 m it sees nothing (the bumper
                                 # and stall_time catch what it misses)
    depth_stride: 4              # use every 4th depth row and column
    depth_timeout: 0.5           # s; the OAK-D streams depth at 15-30 Hz
    settle_timeout: 2.0          # s; time for the base to come to rest after stopping
    frame_timeout: 2.0           # s; wait this long for a depth frame taken at rest

/**/navigation:
  ros__parameters:
    action_service: base_controller/execute  # actions go to the base controller, not sim/step
    step_timeout: 30.0           # s; > action_timeout + settle_timeout + frame_timeout
    sync_timeout: 10.0           # s; a labeller on a GPU box over Wi-Fi may need seconds
    reliable_sensors: false      # REP 2003: sensor streams best effort on a robot
    map_frame: map               # the localiser's fixed frame (REP 105)
    inflation_margin: 0.04       # m; planning inflation: robot.radius (0.18) plus 4 cm
                                 # for localisation error (> the corridor's radius)
    max_steps: 500               # the paper's step budget per goal
    verify_look_down: false      # the OAK-D cannot tilt: base_controller refuses LOOK_DOWN
    sync_slop: 0.03              # s; the OAK-D stamps colour and stereo depth at their own
                                 # exposures, 10-30 ms apart at 30 fps (check yours:
                                 # ros2 topic echo <topic> --field header.stamp); less
                                 # than one 33 ms period

/**/mapping:
  ros__parameters:
    inflation_margin: 0.04       # m; inflation of frontier reachability (as navigation)
    min_depth: 0.35              # m; the OAK-D Pro's stereo minimum at 640x400
    max_depth: 4.0               # m; stereo depth error grows with distance squared
    obstacle_min_height: 0.10    # m; lower returns (stereo floor noise, cables) are floor
    obstacle_max_height: 0.50    # m; what a 0.36 m robot can hit, with a margin
    max_speed: 1.0               # m/s; faster implied motion is a localisation jump
    reliable_sensors: false      # REP 2003: best effort
    map_frame: map               # the localiser's fixed frame
    sync_slop: 0.03              # s; camera_info and pose to the depth frame (as navigation)

/**/memory:
  ros__parameters:
    reliable_sensors: false      # REP 2003: best effort
    map_frame: map               # frame of entry positions
    scene_key: home              # the memory group loaded at start-up (one per floor)
    sync_slop: 0.03              # s; colour to depth, detections to colour (as navigation)
    max_detection_delay: 3.0     # s; a detector on a GPU box over Wi-Fi answers in 0.2-2 s
    max_buffered_frames: 100     # 3.3 s of 30 Hz frames, each with its colour and depth

/**/camera_pose:
  ros__parameters:
    source: localisation         # odom + the localiser's pose (AMCL's /amcl_pose, remapped to
                                 # localisation_pose); "odometry" for a run without a map
    map_frame: map               # the localiser's fixed frame
    odom_frame: odom             # the Create 3's odometry frame (REP 105)
    base_frame: base_link
    max_extrapolation: 0.05      # s; the Create 3 publishes odom at ~20 Hz: at most one period
    reliable_sensors: false      # REP 2003: best effort

/**/detector:
  ros__parameters:
    image_format: jpeg           # ~10x smaller than PNG over Wi-Fi to the model's machine
    max_side: 640                # the OAK-D's 1280x800 colour is downscaled before sending
    min_period: 0.2              # s; at most 5 requests a second (Wi-Fi and the GPU's share)
    timeout: 5.0                 # s; a reply later than this is refused and counted
    reliable_sensors: false      # REP 2003: best effort
