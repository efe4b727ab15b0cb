# A frontier waypoint: one DBSCAN cluster of frontier cells.
uint32 id
# Reachable waypoint in the map frame (z = floor height).
geometry_msgs/Point position
# Number of frontier cells in the cluster.
uint32 size
