# One DSS-14 AGC sample: the received carrier power averaged over a 5-s
# window, converted to dB by scale factors and quantised (memo Section II).
# Published by the AGC receiver emulator on /ground/agc/x_band and
# /ground/agc/s_band.  Invalid samples are published and recorded too,
# flagged, and never fed to the filter.

uint8 BAND_S=0                    # 2.295 GHz
uint8 BAND_X=1                    # 8.415 GHz

std_msgs/Header header            # stamp: sim time of the END of the averaging window; frame_id: "dss14"
uint64 sequence                   # per band

string station                    # "DSS-14"
uint8 band
float64 signal_dbm                # 5-s average carrier power
float64 averaging_s               # averaging window length (5.0)
float64 quantisation_step_db      # quantum of signal_dbm
bool valid
string invalid_reason             # empty when valid ("not finite", "out of lock", ...)
