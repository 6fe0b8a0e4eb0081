# The eleven error parameters z1..z11 of JPL TM 33-740 (Eqs. 7-12, Table 3),
# in SI units on the wire.  Used for estimates, their 1-sigma, and truth.
#
#   z1  pitch attitude-sensor null offset               rad   (Eq. 7)
#   z2  yaw attitude-sensor null offset                 rad   (Eq. 7)
#   z3  roll attitude-sensor null offset                rad   (Eq. 7)
#   z4  boom deployment error about frame-2 (K) z       rad   (Eq. 8)
#   z5  boom deployment error about frame-3 (N) y       rad   (Eq. 9)
#   z6  boom/dish actuator axis non-orthogonality       rad   (Eq. 10)
#   z7  boom angle telemetry error (pot null, backlash) rad   (Eq. 10)
#   z8  antenna axes non-orthogonality                  rad   (Eq. 11)
#   z9  dish angle telemetry error (pot null, backlash) rad   (Eq. 11)
#   z10 k2, X-band radiation pattern width              rad^-1 (Eqs. 1, 12)
#   z11 X-band boresight signal level at DSS-14         dBm   (Eq. 2)
#
# Table 3 quotes z1..z9 in mrad: multiply by 1000 for display.

float64[9] z1_to_z9_rad
float64 z10_per_rad
float64 z11_dbm
