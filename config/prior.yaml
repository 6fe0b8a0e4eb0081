# A priori error parameters: memo Table 3, "A Priori" columns (initial value,
# 1-sigma accuracy), in Table 3's units.  Keys carry the unit: _mrad for
# z1..z9, _per_rad for z10 (rad^-1), _dbm for z11.  Loaded strictly by
# hga_pointing.config.load_prior, which converts to SI (rad, rad^-1, dBm).
#
# Section V: the a priori came from the pre-flight calibration (Reference 6)
# of the radiation pattern and "somewhat degraded values of the APS structure
# calibration" (launch shock, boom deployment).  The posterior of one
# calibration is the prior of the next, except z11.

z1_mrad: {value: 0.0, sigma: 1.5}    # pitch attitude-sensor null offset, Eq. (7)
z2_mrad: {value: 0.0, sigma: 1.5}    # yaw attitude-sensor null offset, Eq. (7)
z3_mrad: {value: 0.0, sigma: 0.3}    # roll attitude-sensor null offset, Eq. (7)
z4_mrad: {value: 0.0, sigma: 3.1}    # boom deployment error about frame-2 z, Eq. (8)
z5_mrad: {value: 0.0, sigma: 6.6}    # boom deployment error about frame-3 y, Eq. (9)
z6_mrad: {value: 0.0, sigma: 3.1}    # boom/dish actuator axis non-orthogonality, Eq. (10)
z7_mrad: {value: 0.0, sigma: 13.1}   # boom angle telemetry error, Eq. (10)
z8_mrad: {value: 0.0, sigma: 3.5}    # antenna axes non-orthogonality, Eq. (11)
z9_mrad: {value: 0.0, sigma: 3.1}    # dish angle telemetry error, Eq. (11)
z10_per_rad: {value: 90.899, sigma: 0.010}   # k2, main-lobe pattern width, Eqs. (1), (12)

# z11, signal level: Table 3's 0.00 +- 1.00 dBm is read as a DEVIATION from
# the predicted link level (hga_pointing.model.link: space loss over the
# Earth range plus the transmitter/antenna constant), not an absolute level
# (its estimates are -119.50 to -148.14 dBm).  It is re-centred on the new
# prediction at every calibration, with variance 1.0 dBm^2 and zero
# correlations (Section V).
z11_dbm: {value: 0.0, sigma: 1.0}

# Optional: full 11x11 correlation matrix (rows/columns z1..z11, unit
# diagonal, symmetric, positive definite).  Absent = diagonal, as Table 3
# gives only 1-sigma values.
# correlation:
#   - [1.0, 0.0, ...]
