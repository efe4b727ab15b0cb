# Parameters of the navigation node (goal service and action, Algorithm 1, verification).
# The robot is robot.* (oval_ros/robot.py); min_share, share_step and rejection_factor are
# shared with memory (oval_ros/memory/shared_rule.py): set them for both in a /**: section.
/**:
  ros__parameters:
    # --- read-only (fixed at start: each description says why) ---
    seed: 0                       # agent seed; goal k uses seed*100003 + k
    action_service: sim/step      # ExecuteAction-type service executing discrete actions:
                                  # sim/step (simulator) or base_controller/execute (real base)
    motion_mode: discrete         # discrete: the paper's actions; continuous: paths to the
                                  # base's FollowPath action while perceiving
    follow_path_action: base_controller/follow_path  # the base's FollowPath (continuous mode)
    reliable_sensors: false       # true: reliable sensor subscriptions (reproducible runs)
    max_future_stamp: 2.0         # inputs further ahead of the node clock are refused (s)
    sync_slop: 0.03               # detections/colour join the nearest frame within this (s)
    map_frame: map                # frame of map and poses
    map_resolution: 0.05          # the mapping node's cell size (m)
    inflation_margin: 0.0         # the planner keeps robot.radius + this from obstacles (m)
    vlm_base_url: ""              # OpenAI-compatible vision endpoint for phi ("" = env)
    vlm_model: ""                 # vision model ("" = env OVAL_VLM_MODEL); key only from env OVAL_VLM_API_KEY
    vlm_timeout: 30.0             # endpoint timeout (s); on failure phi comes from detections
    use_vision_endpoint: false    # phi from the vision endpoint instead of detections
    min_box_fraction: 0.004       # smallest box (image fraction) the detector names reliably:
                                  # how close a place must be seen to count as searched
    # --- settable at runtime (validated), applied at once ---
    max_goal_length: 64           # longer goal strings are refused
    sync_timeout: 10.0            # wait this long for map/frontiers/memory of a frame (s)
    step_timeout: 30.0            # answer timeout of the action service and memory/query (s)
    query_retry: 3.0              # memory/query resent when unanswered this long (s)
    action_retry: 10.0            # unanswered action: a STOP (no-op) fetches the frame (s)
    redecide_period: 0.5          # continuous mode: decide again this often while moving (s)
    # --- settable at runtime (validated), applied from the next goal ---
    a_d: 1.0                      # frontier score o_d + o_s + o_f (paper constants)
    a_s: 0.5
    a_f: 1.0
    sigma_d: 1.0                  # paper: Sigma = 1e6 mm^2, i.e. sigma = 1 m
    sigma_s: 1.0
    sigma_f: 1.0
    d_th: 5.0                     # o_d is 0 beyond this distance (m)
    use_distance: true            # ablation switches, one per score term
    use_semantic: true
    use_footprint: true
    frontier_choice: argmax       # argmax (repeatable) or softmax (seeded)
    softmax_temperature: 0.1      # temperature of the softmax choice
    max_steps: 500                # step budget per goal (paper)
    look_around_turns: 12         # 12 x 30 deg
    goal_radius: 0.7              # candidate reached within this distance (m)
    target_step_cap: 150          # steps before a target is given up
    frontier_policy: nearest      # nearest, or score (OVAL's; did not pay: docs/method.md)
    use_verification: false       # turn 360 deg and verify before STOP (did not pay)
    omega: 0.5                    # S = omega*phi + (1 - omega)*C (paper)
    verify_threshold: 0.4         # STOP iff S >= this ...
    verify_min_phi: 0.0           # ... and phi >= this (0 = the paper's rule: S alone)
    verify_look_down: true        # an entry in none of the views: look again tilted down
    verify_at_candidate: false    # true: phi counts only goal boxes over the candidate
    verify_approach_frames: 0     # phi also counts goal boxes over the candidate in the frames
    verify_approach_range: 3.0    # before the turn taken within this many metres of it
    reapproach_attempts: 0        # an inconclusive verification: again from another side
    path_clearance: 0.1           # continuous mode: paths keep this beyond the radius (m)
    turn_speed: 1.0               # continuous mode: look-arounds and verification turns at most
                                  # this fast (rad/s; 0 = the base's limit): a frame per 30 deg
    search_unsearched: true       # nothing left: search where the goal could not be seen yet
