"""Launch the real robot's graph on the simulator playing a velocity-driven base, without its
privileged outputs.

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
        Node(package='oval_ros', executable='sim_bridge', name='sim_bridge',
             output='screen',
             parameters=[os.path.join(config, 'sim_bridge.yaml'),
                         os.path.join(config, 'rehearsal.yaml')]),
        Node(package='oval_ros', executable='sim_detection_server', name='sim_detection_server',
             output='screen',
             parameters=[os.path.join(config, 'sim_detection_server.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'seed': 0,
                          'latency': 0.2,
                          'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='detector', name='detector',
             output='screen',
             parameters=[os.path.join(config, 'detector.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='camera_pose', name='camera_pose',
             output='screen',
             parameters=[os.path.join(config, 'camera_pose.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='base_controller', name='base_controller',
             output='screen',
             parameters=[os.path.join(config, 'base_controller.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'use_sim_time': True}]),
        Node(package='oval_ros', executable='mapping', name='mapping',
             output='screen',
             parameters=[os.path.join(config, 'mapping.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='memory', name='memory',
             output='screen',
             parameters=[os.path.join(config, 'memory.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='navigation', name='navigation',
             output='screen',
             parameters=[os.path.join(config, 'navigation.yaml'),
                         os.path.join(config, 'rehearsal.yaml'),
                         {'seed': 0,
                          'max_steps': 500,
                          'use_sim_time': True,
                          'reliable_sensors': True}]),
    ])
