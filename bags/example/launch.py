from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
        Node(package='hga_pointing', executable='recorder', name='recorder', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='mission_clock', name='mission_clock', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='navigation', name='navigation', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='attitude_control', name='attitude_control', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='aps_emulator', name='aps_emulator', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='dss14_agc', name='dss14_agc', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='calibration', name='calibration', parameters=['/tmp/exbag/example/params.yaml'], output='screen'),
    ])
