# APS gimbal telemetry of both actuators.  Published by the APS emulator on
# /spacecraft/aps/telemetry.  Boom psi_B and dish psi_D of Table 1.

std_msgs/Header header            # stamp: sim time of the sample; frame_id: "hga"
uint64 sequence

hga_msgs/GimbalAxisTelemetry boom
hga_msgs/GimbalAxisTelemetry dish
uint64 commands_accepted          # Slew goals accepted since start
uint64 commands_rejected          # Slew goals refused since start
