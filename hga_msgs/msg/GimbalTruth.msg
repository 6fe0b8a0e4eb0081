# Ground truth of both APS axes.  Published ONLY on /truth/aps.

std_msgs/Header header            # stamp: sim time; frame_id: "hga"
uint64 sequence

hga_msgs/GimbalAxisTruth boom
hga_msgs/GimbalAxisTruth dish
