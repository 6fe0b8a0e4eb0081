"""The calibration campaign's node graph, for a normal ROS 2 install.

    ros2 launch hga_pointing campaign.launch.py [speedup:=0.0] [lockstep:=true] [seed:=0]
        [truth:=FILE] [schedule:=FILE] [faults:=FILE] [bags:=bags] [name:=campaign] [max_calibrations:=0]

The processes and their parameters come from the description hga-campaign
uses (``hga_pointing.cli.orchestrator.launch_processes``), so both start the
same graph.  hga-campaign adds what a launch file cannot: it watches the
graph, prints the progress and writes the scored result.
"""

from launch_ros.actions import Node

from hga_pointing.cli.orchestrator import LAUNCH_ARGUMENTS, launch_processes
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration


def _nodes(context, *args, **kwargs):
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in LAUNCH_ARGUMENTS}
    return [Node(package="hga_pointing", executable=process.executable, name=process.executable,
                 parameters=[process.parameters], output="screen")
            for process in launch_processes(values)]


def generate_launch_description():
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=default, description=text)
         for name, default, text in LAUNCH_ARGUMENTS]
        + [OpaqueFunction(function=_nodes)])
