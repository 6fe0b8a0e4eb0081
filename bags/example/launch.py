import os

from launch import LaunchDescription
from launch_ros.actions import Node

PARAMS = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'params.yaml')


def generate_launch_description():
    return LaunchDescription([
        Node(package='hga_pointing', executable='recorder', name='recorder', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='mission_clock', name='mission_clock', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='navigation', name='navigation', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='attitude_control', name='attitude_control', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='aps_emulator', name='aps_emulator', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='dss14_agc', name='dss14_agc', parameters=[PARAMS], output='screen'),
        Node(package='hga_pointing', executable='calibration', name='calibration', parameters=[PARAMS], output='screen'),
    ])
