# Model settings, in human units (the key suffix is the unit).  The single
# place of these defaults: hga_pointing.config.load_models reads it strictly
# (every key required, no unknown keys) into frozen dataclasses in SI, and
# the campaign maps those onto the model classes.  "memo" = TM 33-740;
# "assumption" = not in the memo, chosen here and documented.

measurement_noise:
  antenna_noise_db: 0.14        # memo Section III: 35 K cold-sky noise = 0.14 dB 1-sigma
  pattern_residual_db: 0.1      # memo Section II: main-lobe model residual < 0.1 dB 1-sigma

agc:                            # DSS-14 AGC (memo Sections II and IV, Fig. 8); hga_pointing.model.agc.AgcConfig
  step_s: 1.0                   # internal step at which the true level is sampled: the 1-Hz truth telemetry period
  averaging_s: 5.0              # memo: voltages averaged over five-second intervals
  delay_s: 2.0                  # pure delay of the AGC electronics; with the 5 s average the lag is 7 s (memo: 5-10 s)
  damping_ratio: 0.5            # underdamped second-order electronics: 16 % overshoot ...
  overshoot_duration_s: 7.0     # ... whose first lobe lasts pi / w_d = 7 s (memo: 5-10 s)
  scale_factor_ratio: 1.0       # ground / true voltage-to-dB scale factor; 1 = exact
  scale_reference_dbm: -150.0   # level at which a scale-factor error has no effect (assumption)
  quantisation_step_db: 0.05    # assumption: the memo says "then quantized" but gives no step
  threshold_dbm: -175.0         # receiver lock threshold (assumption)

transient_rejection:            # memo Section IV; hga_pointing.sequencing.transients.TransientConfig
  pre_margin_s: 0.0             # slew window padding before the start
  post_margin_s: 20.0           # after the stop: lag + overshoot, 2 x 10 s (memo: ~2.5 of 3 min stay valid)
  jump_sigmas: 5.0              # jump threshold, in sigmas of a difference of two samples
  settle_sigmas: 3.0            # stability threshold, same units
  pre_samples: 2                # samples before a jump also rejected (= streaming decision delay)
  post_samples: 4               # samples after a jump rejected before settling is tested

limit_cycle:                    # attitude control, cold-gas jets (memo Sections II and V);
                                # hga_pointing.model.attitude.LimitCycleConfig, one per axis
  deadband_deg: 0.25            # memo: +-0.25 deg per axis
  # Rate after a minimum-impulse jet firing (assumption; the memo gives none).
  jet_rate_urad_per_s: {pitch: 10.0, yaw: 10.0, roll: 10.0}
  # Constant disturbance acceleration, solar-pressure-like (assumption);
  # with the rate above a two-sided cycle of period ~29.5 min.
  disturbance_urad_per_s2: {pitch: 0.002, yaw: 0.002, roll: 0.002}

backlash:                       # memo Sections IV and V
  internal_deg: 0.16            # actuator-internal, per axis
  structural_boom_deg: 0.25     # actuator-external, found in flight from calibration 3 on
  structural_dish_deg: 0.10

boresight:
  # S-band boresight direction in frame G relative to the X-band one
  # (assumption on direction; magnitude 3.905 mrad = 0.224 deg reproduces
  # Table 4, where every S residual = X residual + 0.22 deg).
  s_band_offset_x_mrad: 3.0
  s_band_offset_y_mrad: -2.5

link:                           # hga_pointing.model.link: S_pred = C - 20 log10(4 pi R / lambda)
  # X: C = -119.50 dBm (Table 3, z11 at calibration 1) + 248.16 dB space loss
  # at the trajectory's calibration-1 range 7.2567e9 m (day 19).
  x_band_constant_dbm: 128.66
  # S: nominal budget (assumption): 20 W (43 dBm) + 28 dBi HGA + 61 dBi DSS-14 - 2 dB.
  s_band_constant_dbm: 130.0

filter:
  gate_sigma: 5.0               # innovation gate, in innovation standard deviations
  iterations: 3                 # iterated-EKF linearisations per sample (1 = plain EKF)
  # External (structural) backlash the ground allows for until it has
  # measured it with the revised pattern (assumption: the memo's flight
  # values, the size the ground learnt to expect after calibrations 1-2).
  # Samples on either side of the hysteresis then carry an unknown +-g/2.
  backlash_allowance_boom_deg: 0.25
  backlash_allowance_dish_deg: 0.10

acquisition:                    # Earth acquisition before the pattern; hga_pointing.sequencing.acquisition
  # The set-up point is judged from the AGC samples of the pattern's first
  # (acquire) slot; without the main lobe there (predicted boresight level
  # - 10 dB, Section II, - level_sigmas x sigma(z11)) the ground searches.
  enabled: true
  extent_deg: 7.0               # search the set-up point +-7 deg on each axis, within the actuator ranges
  step_deg: 1.0                 # lattice step, a multiple of 0.25 deg: every direction within 0.71 deg of a probe
  dwell_s: 40.0                 # from the antenna stopping at a probe to its judgement
  settle_s: 15.0                # samples stamped earlier are not used: one 5-s average + the 10-s transient (Section IV)
  level_sigmas: 2.0             # main-lobe threshold margin, in sigmas of the prior z11
  confirm_db: 5.0               # the re-centred best must be within 5 dB (+ margin) of the prediction: else a side lobe

flip_flop_reset:
  # What the flip-flop (day 111) throws away (memo Section V; the memo
  # leaves it open, README "How the emulation maps the memo"): none | compensation_only |
  # covariance | all.  compensation_only keeps the filter state and only
  # discards the primary-solution pointing compensation (Fig. 9);
  # covariance re-inflates the parameters listed below to their a priori
  # variance and zeroes their correlations; all restarts from the prior.
  policy: compensation_only
  covariance_parameters: [z4, z5, z6, z7, z8, z9]

profile:                        # HGA command profile (memo Section V, Fig. 12)
  s_band_fit_tolerance_deg: 0.96       # memo: profile approximation error allowed up to 0.96 deg in cruise
  s_band_max_step_boom_deg: 0.87       # memo: commanded step during S-band operations up to 0.87 deg boom ...
  s_band_max_step_dish_deg: 0.37       # ... and 0.37 deg dish (gives the 0.47 deg update error)
  x_band_updates_per_pass: 2           # memo: X-band pointing optimised at station rise, updated once or twice
  x_band_profile_and_update_deg: 0.12  # memo: combined X-band profile and update error limit

budget:                         # hga_pointing.estimation.budget (Table 4)
  # Fraction of each axis' structural backlash left after the backlash
  # calibration (calibration 3 on).  The worst-case term is half the total
  # backlash per axis; after calibration the dish is commanded from the
  # calibrated side, leaving its internal half-backlash only:
  # hypot((0.16 + 0.25)/2, 0.16/2) = 0.220 deg (memo: 0.22).
  structural_backlash_remaining_boom: 1.0
  structural_backlash_remaining_dish: 0.0
  # false: gimbal-axis terms (backlash, command update/resolution) are
  # combined at their worst geometry (hypot of the per-axis angles), as the
  # memo's geometry-independent numbers are; true: mapped through the
  # current dish angle (a boom error moves the beam by |cos dish| times it).
  map_gimbal_terms_to_geometry: false
