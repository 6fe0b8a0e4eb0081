"""hga_pointing: Mariner 10 high-gain antenna pointing calibration (JPL TM 33-740).

The pure core (``model``, ``estimation``, ``sequencing``) imports no ROS;
``nodes`` are thin rclpy shells over it; ``bag`` reads and writes MCAP bags.
"""

__version__ = "0.1.0"
