"""Launch the stepped simulator's graph (sim_bridge, auto_labeller, mapping, memory,
navigation).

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
             parameters=[os.path.join(config, 'sim_bridge.yaml')]),
        Node(package='oval_ros', executable='auto_labeller', name='auto_labeller',
             output='screen',
             parameters=[os.path.join(config, 'auto_labeller.yaml'),
                         {'seed': 0,
                          'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='mapping', name='mapping',
             output='screen',
             parameters=[os.path.join(config, 'mapping.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='memory', name='memory',
             output='screen',
             parameters=[os.path.join(config, 'memory.yaml'),
                         {'use_sim_time': True,
                          'reliable_sensors': True}]),
        Node(package='oval_ros', executable='navigation', name='navigation',
             output='screen',
             parameters=[os.path.join(config, 'navigation.yaml'),
                         {'seed': 0,
                          'max_steps': 500,
                          'use_sim_time': True,
                          'reliable_sensors': True}]),
    ])
