from launch import LaunchDescription
from launch_ros.actions import Node


def generate_launch_description():
    return LaunchDescription([
        Node(package='hga_pointing', executable='recorder', name='recorder', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='mission_clock', name='mission_clock', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='navigation', name='navigation', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='attitude_control', name='attitude_control', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='aps_emulator', name='aps_emulator', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='dss14_agc', name='dss14_agc', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
        Node(package='hga_pointing', executable='calibration', name='calibration', parameters=['/work/main/bags/example/params.yaml'], output='screen'),
    ])
