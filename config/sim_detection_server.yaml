# Parameters of the simulated detection server (the evaluator's stand-in for a GPU model in a
# rehearsal: sim_bridge with outputs: drivers). HTTP contract: sim_bridge/detection_server.py.
/**:
  ros__parameters:
    # --- all read-only (fixed at start: each description says why) ---
    port: 0                   # TCP port on 127.0.0.1 (0: any free port, logged at start;
                              # config/rehearsal.yaml pins the one its detector posts to)
    seed: 0                   # labeller noise seed; each frame's noise is seeded by (seed, stamp)
    noise_scale: 1.0          # multiplier of every labeller error rate (0 = perfect labeller)
    vocabulary_file: ""       # YAML of wordings per category ("" = the built-in one)
    buffer_frames: 50         # recent frames a request can match (10 s at 5 Hz; ~0.6 MB each)
    depth_slop: 0.05          # largest colour-to-depth stamp gap when joining a frame (s)
    latency: 0.0              # delay of every answer (s): the model's inference time
    latency_jitter: 0.0       # plus a uniform extra delay in [0, latency_jitter] (s)
    error_rate: 0.0           # probability of an HTTP 500 per request
    timeout_rate: 0.0         # probability of a hang of hang_time, then a 504
    garbage_rate: 0.0         # probability of a 200 whose body is not JSON
    hang_time: 10.0           # an injected hang (s): make it longer than the client's timeout
    injection_seed: 0         # seed of the latency jitter and the injected faults
    reliable_sensors: false   # true: reliable sensor subscriptions (reproducible runs)
    report_period: 10.0       # log served/failed counts this often when they changed (s)
