# The real robot's graph rehearsed in simulation (oval_mission --rehearsal,
# launch/oval_rehearsal.launch.py): pass this file to every node after its own config file.
# sim_bridge plays a velocity-driven base and publishes only what a robot's drivers publish;
# the stand-in model server answers the detector's HTTP requests from what was rendered.
# test/test_rehearsal.py checks that every key here is a parameter its node declares.
# The simulated robot with a quick base and an RGB-D camera's 0.1 m minimum range:
/**:
  ros__parameters:
    robot:
      sensor:
        depth_min: 0.1           # m; nearer is -inf; with 0.5 m the safety corridor sees
                                 # "gap 0" beside every wall and refuses forward moves
      limits:
        max_linear_speed: 0.8    # m/s; about 1 s per 0.25 m step or 30 deg turn
        max_angular_speed: 3.0   # rad/s
        linear_accel: 4.0        # m/s^2
        angular_accel: 15.0      # rad/s^2

/**/sim_bridge:
  ros__parameters:
    mode: cmd_vel                # cmd_vel in, odom out, camera streams at camera_rate
    outputs: drivers             # no segmentation, no ground-truth pose: what drivers publish
    camera_rate: 5.0             # Hz; every frame goes through detector, mapping and memory
    max_linear: 1.0              # m/s; the driver's limits sit above the controller's
    max_angular: 3.5             # rad/s

/**/sim_detection_server:
  ros__parameters:
    port: 8765                   # the detector's url below
    latency: 0.2                 # s per image: a GPU model's (oval_mission --detector-latency)

/**/detector:
  ros__parameters:
    backend: http                # the plain detection contract (docs/detector.md)
    url: "http://127.0.0.1:8765/detect"
    image_format: png            # lossless: the stand-in server matches frames by pixels
    timeout: 10.0                # s; above the slowest latency the benchmark tries (2 s)

/**/base_controller:
  ros__parameters:
    approach_gain: 5.0           # 1/s; with 10 at 50 Hz an action ran past action_timeout
    control_rate: 25.0           # Hz
    safety_distance: 0.05        # m; at most 0.25 - robot.radius (see real_robot.yaml)
    lateral_margin: 0.0          # m; the corridor is the robot's width, as the planner's
    near_range: 0.1              # m; = robot.sensor.depth_min: -inf nearer is an obstacle

/**/navigation:
  ros__parameters:
    action_service: base_controller/execute  # actions driven closed-loop on cmd_vel + odom
    inflation_margin: 0.04       # m; the real robot's: paths keep robot.radius + 4 cm from
                                 # obstacles (the continuous mode's base touched furniture
                                 # 124 times in the default mission without it)
    verify_look_down: false      # base_controller refuses LOOK_DOWN (a fixed camera)

/**/mapping:
  ros__parameters:
    inflation_margin: 0.04       # m; frontier reachability as the navigation plans
