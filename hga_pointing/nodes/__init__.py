"""The ROS 2 shell: one module per executable, each a thin rclpy node over the pure core.

Importing this package makes SIGINT stop the process even when it was started with SIGINT
ignored (:func:`hga_pointing.ros_env.stop_on_sigint`): a node executable imports it before
rclpy and numpy, whose imports take seconds in which a stop must not be lost.
"""

from hga_pointing.ros_env import stop_on_sigint

stop_on_sigint()
