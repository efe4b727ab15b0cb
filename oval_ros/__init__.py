"""OVAL: lifelong open-vocabulary object-goal navigation for ROS 2 Jazzy.

The sub-packages ``mapping``, ``memory`` and ``navigation`` (and the modules at this
level other than ``nodes`` and ``ros_convert``) import no ROS: they are plain numpy code.
"""
