"""A map-frame path in the odometry frame the base's path follower works in (no ROS).

The agent plans on the map (``map`` frame); a base's follower closes its loop on odometry
(``odom``), which drifts from the map wherever a localiser corrects it. The relation at a
decision's frame comes from the base's map pose in that frame (the camera pose's) and the
odometry interpolated at the same stamp: ``T_odom_map = T_odom_base(t) · T_map_base(t)⁻¹``,
taken on the ground plane (x, y, yaw) so that a base pitching on its suspension does not
tilt the path. Without a localiser both poses agree and the transform is the identity.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from oval_ros.geometry import yaw_of
from oval_ros.localisation.pose_track import Insert, PoseBuffer, PoseSample, TrackConfig


class OdomLink:
    """Odometry by stamp, and the map -> odom transform of a frame's path."""

    def __init__(self, config: TrackConfig | None = None) -> None:
        self.buffer = PoseBuffer(config or TrackConfig())

    def add(self, sample: PoseSample) -> Insert:
        """One odometry sample (``T_odom_base`` at its stamp)."""
        return self.buffer.add(sample)

    def to_odom(self, points: NDArray[np.float64], stamp_ns: int,
                base_in_map: tuple[float, float, float]) -> NDArray[np.float64] | str:
        """``points`` (N, 2, map frame) in the odom frame, for the base at ``base_in_map``
        (x, y, yaw) at ``stamp_ns``; a string says why not (no odometry around the stamp)."""
        lookup = self.buffer.lookup(stamp_ns, extrapolate=True)
        if not lookup.ok or lookup.base is None:
            return f"no odometry for the frame's stamp: {lookup.reason}"
        odom_yaw = yaw_of(lookup.base)
        rotation = odom_yaw - base_in_map[2]
        c, s = math.cos(rotation), math.sin(rotation)
        rel = np.asarray(points, dtype=np.float64).reshape(-1, 2) - np.array(base_in_map[:2])
        turned = rel @ np.array([[c, s], [-s, c]])
        return turned + lookup.base[:2, 3]
