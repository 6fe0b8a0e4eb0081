# Ground truth of the attitude limit cycle.  Published ONLY on
# /truth/attitude, for the recorder, the AGC emulator and scoring.  The
# estimator and the sequencer never subscribe to it.

std_msgs/Header header            # stamp: sim time; frame_id: "spacecraft_x"
uint64 sequence

float64 pitch_rad                 # true phi_p (Table 1)
float64 yaw_rad                   # true phi_y
float64 roll_rad                  # true phi_r
float64 pitch_rate_rad_per_s
float64 yaw_rate_rad_per_s
float64 roll_rate_rad_per_s
uint32 jet_firings                # cold-gas firings so far (all axes)
