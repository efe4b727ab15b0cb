"""Launch the robot's nodes on a TurtleBot 4 (Create 3 base, OAK-D camera) with a detection
model server.

Rendered from oval_ros.mission.graphs by oval_ros.mission.launch_files: do not edit; run
`python -m oval_ros.mission.launch_files` after changing the graph (a test compares them).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    config = os.path.join(get_package_share_directory('oval_ros'), 'config')
    return LaunchDescription([
        Node(package='oval_ros', executable='detector', name='detector',
             output='screen',
             parameters=[os.path.join(config, 'detector.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('camera/color/image_raw', '/oakd/rgb/image_raw')]),
        Node(package='oval_ros', executable='camera_pose', name='camera_pose',
             output='screen',
             parameters=[os.path.join(config, 'camera_pose.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('odom', '/odom'),
                          ('camera/camera_info', '/oakd/stereo/camera_info'),
                          ('localisation_pose', '/amcl_pose')]),
        Node(package='oval_ros', executable='base_controller', name='base_controller',
             output='screen',
             parameters=[os.path.join(config, 'base_controller.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('cmd_vel', '/cmd_vel'),
                          ('odom', '/odom'),
                          ('camera/depth/image_raw', '/oakd/stereo/image_raw'),
                          ('camera/camera_info', '/oakd/stereo/camera_info')]),
        Node(package='oval_ros', executable='mapping', name='mapping',
             output='screen',
             parameters=[os.path.join(config, 'mapping.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('camera/depth/image_raw', '/oakd/stereo/image_raw'),
                          ('camera/camera_info', '/oakd/stereo/camera_info')]),
        Node(package='oval_ros', executable='memory', name='memory',
             output='screen',
             parameters=[os.path.join(config, 'memory.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('camera/depth/image_raw', '/oakd/stereo/image_raw'),
                          ('camera/camera_info', '/oakd/stereo/camera_info'),
                          ('camera/color/image_raw', '/oakd/rgb/image_raw')]),
        Node(package='oval_ros', executable='navigation', name='navigation',
             output='screen',
             parameters=[os.path.join(config, 'navigation.yaml'),
                         os.path.join(config, 'real_robot.yaml')],
             remappings=[('camera/camera_info', '/oakd/stereo/camera_info'),
                          ('camera/color/image_raw', '/oakd/rgb/image_raw')]),
    ])
