"""pybullet simulator of the OVAL project: procedural worlds, rendering, robot (no ROS here).

``world`` holds the data model and the seeded generator, ``catalog`` the object categories
built from primitives, ``scene`` the pybullet build, ``simulator`` the kinematic robot and
camera, ``topdown`` a map picture, ``cli`` the command line.
"""
