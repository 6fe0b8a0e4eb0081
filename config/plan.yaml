# Constraints and objective of hga-plan (hga_pointing.config.plan.load_plan_constraints).
# Days count from launch (1973 day 307); the encounters and the flip-flop are the
# schedule's events (config/schedule.yaml).

max_calibrations: 10          # at most this many calibrations (the memo flew nine)
min_spacing_days: 4.0         # between two calibration days; the pair at the flip-flop
                              # (one in each solution, the same day) is exempt
first_day: 15                 # earliest calibration day (the memo's first: 19)
last_day: 146                 # latest calibration day (Mercury: 147)
min_elevation_deg: 10.0       # DSS-14 elevation over the whole pass (view period)
flip_flop_pair: true          # a calibration in each solution on the flip-flop day (Table A1: 7, 8)
patterns: [initial_box, revised_backlash]   # allowed (Section IV, Figs. 5-7)
first_patterns: [initial_box] # allowed at the first calibration, which points uncompensated:
                              # the a-priori error (Table 3) moves the revised pattern's
                              # points off the beam, and the prediction averages over the
                              # a-priori offsets, so this is a choice, not a blind spot
half_sizes_deg:               # the half-sizes each pattern may fly, on its grid
  initial_box: [0.72]         # 0.04-deg Incremental steps; kept at Fig. 5's 18 steps, sized
                              # for the a-priori error (Section IV)
  revised_backlash: [0.75]    # 0.125-deg Position-mode grid, kept at 0.75.  The prediction improves
                              # with the size up to 1.0 (README: 0.30' at 0.75, 0.22' at 1.0 on
                              # the planned schedule), but it predicts each sample at z11's prior
                              # mean and the limit cycle's centre; a 1.0 pattern's corners sit
                              # within 2.4 dB of the -10 dB level screen and, flown, fall below it:
                              # a plan at 1.0 flew 30 % worse than predicted (200 runs), one at
                              # 0.75 within 10 %
objective: mercury            # mercury | venus | weighted: the 3-sigma semi-major there
weights: {venus: 1.0, mercury: 1.0}          # objective: weighted, the sum of weight x semi-major
search:
  day_steps: [1, 2, 4, 8, 16, 32]   # moves of one calibration tried per sweep, days (both ways)
  max_sweeps: 12                # coordinate-descent sweeps at most
  insertion_stride_days: 2      # one more calibration is tried every this many days
