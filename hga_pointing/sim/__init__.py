"""Pure simulation plumbing shared by the offline campaign and the nodes: sim
clock, seeded random streams, and the spacecraft/ground emulators assembled
from the model modules.  No rclpy."""
