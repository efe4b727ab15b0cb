# Parameters of the simulated open-vocabulary auto-labeller.
/**:
  ros__parameters:
    # --- all read-only (fixed at start: each description says why) ---
    seed: 0                   # noise seed; each frame's noise is seeded by (seed, stamp)
    noise_scale: 1.0          # multiplier of every error rate (0 = perfect labeller)
    vocabulary_file: ""       # YAML of wordings per category ("" = the built-in one)
    reliable_sensors: false   # true: reliable sensor subscriptions (reproducible runs)
    max_future_stamp: 2.0     # frames further ahead of the node clock are refused (s)
    max_backwards_stamp: 1.0  # further back than the newest frame = restart: resync (s)
    sync_slop: 0.03           # segmentation matched to the depth frame within this (s)
