# An Earth acquisition search of one calibration, published once it ends
# (hga_pointing.sequencing.acquisition): the set-up point showed no main lobe.
# Published on /ground/calibration/acquisition, reliable + transient_local.
# Angles are telemetry (pot) frame shaft angles, as the Slew goals command them.

std_msgs/Header header            # stamp: when the search ended (sim time)
uint64 sequence

uint32 calibration_number         # Table A1 number
bool found                        # a main lobe was found and confirmed
float64 expected_boom_rad         # the expected Earth direction, where the pattern would have been flown
float64 expected_dish_rad
float64 centre_boom_rad           # where the pattern is flown: re-centred if found, else the expected direction
float64 centre_dish_rad
float64 predicted_level_dbm       # the pass's prior boresight level (z11)
float64 threshold_dbm             # the lowest level judged in the main lobe
float64 started_s                 # sim time the search started
float64 ended_s                   # sim time it ended

# Every judged probe, in order; the set-up point first.
float64[] probe_boom_rad
float64[] probe_dish_rad
float64[] probe_level_dbm         # mean of the probe's 5-s AGC averages; NaN: fewer than two finite
uint32[] probe_samples            # finite samples averaged
string[] probe_stage              # "setup", "search" (the lattice) or "refine" (the re-centring climb)
bool[] probe_in_main_lobe
