"""Late detections joined to the frame they were computed on (no ROS).

A detector on a GPU box answers 0.2-2 s after its colour image, stamped with that image's
stamp; by then newer frames have arrived. :class:`DetectionJoiner` keeps the recent complete
frames (colour, depth, camera_info, pose already matched), keyed by their colour stamp, and
joins each detection set to the frame whose colour stamp is nearest to the set's stamp within
``slop``, never to the newest frame. It is the frame synchroniser with the detections as the
pivot, so the matching rules are those of :mod:`oval_ros.sync`:

- a detection set that arrives before its frame (a fast labeller) waits for it, at most
  ``max_waiting`` sets;
- frames are kept while a detection set may still come for them: up to ``max_delay``
  seconds behind the newest stamp seen and ``max_frames`` frames; one older than the last
  joined set is forgotten (detections arrive in order);
- a set whose frame is gone (or never came) is discarded and counted.
"""

from __future__ import annotations

from collections.abc import Callable

from oval_ros.sync import StampSynchronizer

DETECTIONS = "detections"
FRAME = "frame"


class DetectionJoiner(StampSynchronizer):
    """Add ``FRAME`` items by colour stamp and ``DETECTIONS`` by their stamp; each joined
    pair comes back as ``{DETECTIONS: ..., FRAME: ...}``."""

    def __init__(self, slop: float, max_delay: float, max_frames: int, max_waiting: int = 8,
                 on_discard: Callable[[str], None] | None = None) -> None:
        super().__init__((DETECTIONS, FRAME), max_waiting, on_discard, pivot=DETECTIONS,
                         slop=slop, max_buffered=max_frames, max_age=max_delay)
