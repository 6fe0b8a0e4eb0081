# Default hidden truth for simulated campaigns: the error parameters the
# simulated spacecraft really has.  Units as Table 3: mrad for z1..z9, rad^-1
# for z10.  Loaded strictly by hga_pointing.config.load_truth; a user truth
# file may give only some keys, the rest are taken from this file.
#
# Inspiration (memo Table 3 estimates, calibrations 1 / 5 / 11), and why not
# as-is: the memo's late estimates lie far outside its own a priori (z2 =
# 18.2 mrad against sigma 1.5 is 12 sigma; z7 = 35.6 against 13.1; z9 = 30.0
# against 3.1; z10 = 90.116 against 90.899 +- 0.010 is 78 sigma).  A truth
# drawn from so far outside the prior would make the filter's consistency
# tests (NEES, innovation gating at 5 sigma) fail by construction, so each
# value below takes the sign and, where possible, the value of a memo
# estimate, capped to within 2 sigma of the prior.  The whole vector has
# chi-square 12.8 for 10 degrees of freedom under the prior (p ~ 0.23).
#
#   param   value   memo (cal 1 / 5 / 11)    prior sigma   |value|/sigma
z1_mrad: 1.5     #  0.0 /  0.0 / 10.4          1.5           1.0 (sign of cal 11, capped)
z2_mrad: 2.7     #  0.7 /  2.7 / 18.2          1.5           1.8 (cal 5)
z3_mrad: -0.1    # -0.1 / -0.1 /  0.1          0.3           0.3 (cal 1, 5)
z4_mrad: 4.5     # 11.1 / 10.4 / 10.4          3.1           1.5 (sign of all three, capped)
z5_mrad: 3.3     # -6.1 / 24.8 /  3.3          6.6           0.5 (cal 11)
z6_mrad: 1.8     #  5.5 /  1.8 / 11.1          3.1           0.6 (cal 5)
z7_mrad: 15.0    # 20.9 / 15.0 / 35.6         13.1           1.1 (cal 5)
z8_mrad: 2.5     #  1.8 /  2.5 /  9.8          3.5           0.7 (cal 5)
z9_mrad: 5.5     # 11.4 /  5.5 / 30.0          3.1           1.8 (cal 5)
z10_per_rad: 90.890  # 90.753 / 90.430 / 90.116  0.010       0.9 (the memo's downward drift, capped)

# z11: per-calibration signal-level offsets, dBm, as DEVIATIONS from the
# predicted link level (hga_pointing.model.link), the quantity whose prior is
# 0 +- 1 dBm.  Calibrations missing from this mapping are drawn from the
# caller's seeded generator at N(0, z11_offset_sigma_dbm).  (For reference:
# against the link model's space-loss prediction the memo's own z11
# estimates deviate by about -2.8 dB at calibration 5 and -4.2 dB at 11, more
# than the 1 dBm prior allows; they are not used.)
z11_offset_dbm: {1: 0.3, 2: -0.6, 4: 0.8, 5: -1.1, 7: 0.4, 8: 0.5, 9: -0.2, 10: 1.2, 11: -0.9}
z11_offset_sigma_dbm: 1.0
