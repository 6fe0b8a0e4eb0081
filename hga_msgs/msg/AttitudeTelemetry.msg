# Attitude-control (celestial sensor) telemetry as the ground receives it.
# Published by the spacecraft attitude-control emulator on
# /spacecraft/attitude/telemetry.
#
# The angles are the limit-cycle angles phi_p, phi_y, phi_r of memo Table 1
# (frame X -> X', about the spacecraft X, Y, Z axes), as telemetered: the
# true angle minus the sensor null offset (z1..z3, with Eq. 7's Canopus
# coupling in roll), quantised to the telemetry resolution.

std_msgs/Header header            # stamp: sim time of the sample; frame_id: "spacecraft_x"
uint64 sequence                   # +1 per message of this publisher; receivers detect gaps

float64 pitch_rad                 # phi_p, telemetered
float64 yaw_rad                   # phi_y, telemetered
float64 roll_rad                  # phi_r, telemetered
float64 pitch_yaw_resolution_rad  # telemetry quantum, 0.02 deg
float64 roll_resolution_rad       # telemetry quantum, 0.03 deg
