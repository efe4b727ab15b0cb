# Parameters of the sim_bridge node (pybullet world as a robot's sensors).
# The simulated robot is robot.* (oval_ros/robot.py's defaults): its body, camera height,
# field of view and depth range (nearer returns -inf, farther +inf, REP 118). The rendered
# image size width / height defaults to robot.sensor.width / height.
/**:
  ros__parameters:
    # --- all read-only (fixed at start: each description says why) ---
    step_duration: 0.25       # stepped mode: sim time per action (s), published on /clock
    world_seed: 0             # world generated at start-up
    floor: 0                  # floor the robot starts on
    load_on_start: true       # load world_seed at start-up (else wait for sim/reset)
    map_frame: map                # fixed frame of poses (REP 105)
    base_frame: base_link         # robot base frame (REP 105)
    camera_frame: camera_color_optical_frame  # optical frame of the images (REP 103, z forward)
    mode: stepped             # stepped (sim/step actions, reproducible) | cmd_vel (a real driver)
    # cmd_vel mode only:
    physics_rate: 50.0        # integration rate (Hz) on a wall-clock timer
    odom_rate: 50.0           # odom (nav_msgs/Odometry) rate (Hz), <= physics_rate
    camera_rate: 5.0          # camera frames per second (rendering is the expensive part)
    max_linear: 0.5           # commands are clamped to +-max_linear (m/s)
    max_angular: 1.5          # and to +-max_angular (rad/s)
    cmd_vel_timeout: 0.5      # a command older than this counts as zero (s): the watchdog
    odom_noise: 0.0           # std of each tick's relative odometry error (0: odom = map pose)
    odom_seed: 0              # seed of the odometry noise
    odom_frame: odom          # odometry frame (REP 105)
    # What is published: simulator (everything: segmentation, camera/pose, pose, classes) |
    # drivers (cmd_vel mode only: colour, depth, camera_info, odom, /clock, TF; the ground
    # truth only as evaluation/segmentation/image_raw and evaluation/segmentation_classes)
    outputs: simulator
    # drivers outputs only:
    color_exposure_offset: -0.015  # colour stamp minus depth stamp (s); not a multiple of the
                              # physics period: colour never shares a stamp with depth, odom
    color_delay: 0.05         # colour published this long after capture (s of sim time; USB)
