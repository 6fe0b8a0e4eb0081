# Faults injected in sim time: the spacecraft and the station go on, the
# ground does not know they are coming.  Loaded strictly by
# hga_pointing.config.load_faults; hga-campaign --faults FILE (node parameter
# faults_file) takes another file.
#
# downlink_outages: windows in which the ground hears nothing of the
# spacecraft (a station or ground-communications outage): the APS and
# attitude telemetry of the window and the DSS-14 AGC averages that overlap it
# are lost.  The sequencer's link watch then pauses the pattern, degrades the
# points the outage overlaps and recovers (README, "Reliability: bad input
# and faults").  Example, five minutes into calibration 1 (day 19):
#
#   downlink_outages:
#     - {start_days_from_launch: 19.0035, duration_s: 300.0}
downlink_outages: []
