# Mission configuration (hga_pointing).
#
# hga: the HGA clock alpha and cone beta of Table 1, constant for the whole
# flight. The memo does not print them; they were chosen so that the nominal
# Earth track (DE421 + patched-conic Lambert cruise) obeys Section II /
# Table A1: primary only to day 75, both on day 111, secondary only from
# day 135 to 150, each calibration's pair reachable; among those, maximise
# range margin minus 1 deg per day lost from the (75, 135) both-usable window.
# Result: both usable from day 81.5 to day 132.8; smallest margin 18.7 deg.
# Rerun: python -m hga_pointing.cli.mounting --write
hga:
  clock_alpha_deg: 13.9
  cone_beta_deg: 91.0
