# Calibration schedule: memo Table A1 (Calibration Event Summary).
# day_from_launch counts days from launch, 1973 day 307 (3 November).
# Calibrations 3 and 6 were lost (station data problems, a spacecraft
# problem), so nine are listed.  Table A1's "Alternate" solution is the
# secondary one (dish > 90 deg).  Calibrations 7 and 8 are the same day, just
# before and just after the flip-flop.
#
# pattern: initial_box (Fig. 5) for calibrations 1 and 2; the revised
# backlash pattern (Figs. 6-7) "used beginning with the third calibration"
# (Section IV), so for every calibration from 4 on.
# half_size_deg (optional): the pattern's half-size, on its grid (the box in
# 0.04-deg Incremental steps, the revised pattern in 0.125-deg Position-mode
# steps); without it, 0.72 deg for the box (Fig. 5, "CWI 18") and 0.75 deg
# for the revised pattern.
#
# Loaded strictly by hga_pointing.config.load_schedule: numbers unique, days
# non-decreasing, solutions consistent with Section II (primary only before
# day 75, secondary only after day 135).

calibrations:
  - {number: 1,  day_from_launch: 19,  solution: primary,   pattern: initial_box}       # 326, 1973
  - {number: 2,  day_from_launch: 35,  solution: primary,   pattern: initial_box}       # 342, 1973
  - {number: 4,  day_from_launch: 62,  solution: primary,   pattern: revised_backlash}  # 4, 1974
  - {number: 5,  day_from_launch: 73,  solution: primary,   pattern: revised_backlash}  # 15, 1974
  - {number: 7,  day_from_launch: 111, solution: primary,   pattern: revised_backlash}  # 53, 1974
  - {number: 8,  day_from_launch: 111, solution: secondary, pattern: revised_backlash}  # 53, 1974
  - {number: 9,  day_from_launch: 119, solution: secondary, pattern: revised_backlash}  # 61, 1974
  - {number: 10, day_from_launch: 129, solution: secondary, pattern: revised_backlash}  # 71, 1974
  - {number: 11, day_from_launch: 137, solution: secondary, pattern: revised_backlash}  # 79, 1974

# Mission events, days from launch (Table A1; flip-flop: Section II).
events:
  launch: 0        # 307, 1973
  venus: 94        # 36, 1974 (5 February)
  flip_flop: 111   # 17 days after Venus encounter
  mercury: 147     # 89, 1974 (29 March)
