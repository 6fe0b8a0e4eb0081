# The live estimate of z1..z11 (memo Section III, Eq. 13 Kalman filter).
# Published by the calibration node on /ground/calibration/estimate,
# reliable + transient_local (latched: late joiners get the latest).

std_msgs/Header header            # stamp: sim time of the last sample used
uint64 sequence

uint32 calibration_number         # Table A1 numbering (1, 2, 4, 5, 7, ...)
bool final                        # true once the calibration's pass is complete
hga_msgs/ErrorParameters value    # estimate, SI (see ErrorParameters.msg)
hga_msgs/ErrorParameters sigma    # 1-sigma, SI
float64[121] covariance           # full 11x11 covariance, row-major, SI units
                                  # (products of the units of z_i and z_j)
float64[121] prior_covariance     # the covariance this calibration started from (the previous
                                  # estimate after the flip-flop reset; Table 3 a priori at the
                                  # first), same layout: what the pass taught is measured against it
uint32 samples_used               # accepted into the filter, this calibration
uint32 samples_rejected           # gated, transient or invalid, this calibration
uint32 samples_used_total         # accepted since the first calibration
float64 mean_nis                  # mean normalised innovation squared (expect ~1)
float64 last_innovation_db        # last accepted innovation, dB
float64 external_backlash_boom_rad  # estimated structural backlash (revised pattern)
float64 external_backlash_dish_rad
float64 external_backlash_boom_sigma_rad  # 1-sigma of the backlash estimates (the gap prior of the
float64 external_backlash_dish_sigma_rad  # next pass); NaN until a calibration has estimated them
uint32[] degraded_points          # pattern points a fault has degraded so far (link outage, APS
                                  # restart, refused command; 0: the set-up), in order
hga_msgs/PriorCheck prior_check    # final estimate: did the data contradict the prior (and the
                                   # reduction solve it from a wider prior)? Default (not
                                   # contradicted, inflation 0) before the final estimate
