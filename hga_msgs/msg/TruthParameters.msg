# The hidden true error parameters, for scoring.  Published ONLY on
# /truth/parameters (transient_local) by the emulators' truth source.

std_msgs/Header header
uint64 sequence

uint32 calibration_number         # z11 differs per calibration; 0 = static parts only
hga_msgs/ErrorParameters value    # SI
