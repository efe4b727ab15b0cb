"""Open-vocabulary perception behind an endpoint (no ROS): box parsing, the two detector
backends, the prompt and the request scheduler the ``detector`` node adapts."""
