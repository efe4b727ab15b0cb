# Parameters of the open-vocabulary detector node (docs/detector.md: both backends, the
# HTTP contract, figures). Subscribes camera/color/image_raw (rgb8 or bgr8) and the latched
# navigation/status (the goal's words reach the prompt; remap it where the navigation node
# runs under another name: --ros-args -r navigation/status:=/robot/navigation/status);
# publishes detections.
/**:
  ros__parameters:
    # --- read-only (fixed at start: each description says why) ---
    backend: "http"           # "http": the plain detection contract; "vlm": an
                              # OpenAI-compatible chat endpoint (e.g. Qwen2.5-VL on vLLM)
    url: "http://127.0.0.1:8080/detect"  # http: the URL posted to; vlm: the base URL
                              # ending in /v1 (/chat/completions is appended)
    model: ""                 # vlm: the model name sent (required there)
    api_key_env: "OVAL_DETECTOR_API_KEY"  # NAME of the environment variable holding a
                              # bearer key (never the key itself); unset or "" sends none
    reliable_sensors: false   # true: reliable sensor subscriptions (reproducible runs)
    # --- settable at runtime (validated), applied from the next request ---
    timeout: 5.0              # longest wait per socket operation (connect, read) (s)
    min_period: 0.0           # least time between two request starts (s); 0 = as fast as
                              # the server answers (still one request in flight at most)
    max_side: 1024            # longer side of the image sent (px); larger frames are
                              # downscaled and the boxes scaled back
    image_format: "png"       # "png" (lossless: the simulator's stand-in server matches
                              # frames by their exact pixels) or "jpeg" (smaller)
    jpeg_quality: 90          # 1..100, with image_format "jpeg"
    box_format: "pixels"      # vlm: the answer's coordinates: "pixels" (of the image as
                              # sent; Qwen2.5-VL), "normalized_1000" (Qwen2-VL), "normalized_1"
    default_score: 0.5        # vlm: score of a box the answer gives none (VLMs rarely do)
    max_detections: 100       # most boxes kept per frame (the best-scored; the rest counted)
    # --- settable at runtime (validated), applied from the next frame ---
    vocabulary: ["lexicon:"]  # tagging prompts sent with every frame, after the goal's
                              # words; "lexicon:" = the concept names of the curated lexicon
                              # (oval_ros/data/lexicon.yaml); [""] = the goal's words only
