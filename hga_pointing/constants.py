"""The memo's numbers, in one place.

Every constant of JPL TM 33-740 that the code uses lives here, in SI units
(radians, seconds, hertz) with the memo's value and unit in the comment.
Nothing else in the package repeats one of these literals: import it.

Section references are to TM 33-740 ("the memo"); the README's "How the emulation maps the
memo" lists the readings of the scan's typos and ambiguities used here.
"""

from __future__ import annotations

import math

SECONDS_PER_DAY = 86400.0
"""Seconds in a day of the mission time line (days from launch, Table A1)."""

DEG = math.pi / 180.0
"""One degree in radians."""

QUANTISATION_SIGMA = 1.0 / math.sqrt(12.0)
"""1-sigma of a uniform error over one quantum (a telemetry resolution), in quanta."""

MRAD = 1.0e-3
"""One milliradian in radians."""

ARCMIN = DEG / 60.0
"""One arc-minute in radians."""

# --- Frequencies (Section I) -------------------------------------------------
S_BAND_HZ = 2.295e9
"""S-band downlink carrier (telemetry), 2.295 GHz."""
X_BAND_HZ = 8.415e9
"""X-band downlink carrier (ranging), 8.415 GHz."""

# --- Radiation pattern (Section II, Eqs. 1-2) --------------------------------
X_HALF_BEAMWIDTH_3DB_RAD = 0.9 * DEG
"""X-band half-beamwidth at the 3 dB point, 0.9 deg."""
MAIN_LOBE_CALIBRATION_DB = -10.0
"""Calibration measurements use the main lobe from 0 to -10 dB."""
PATTERN_MODEL_RESIDUAL_DB = 0.1
"""Main-lobe model residual against the pre-launch measured pattern, 0.1 dB 1-sigma."""
ANTENNA_NOISE_TEMPERATURE_K = 35.0
"""DSS-14 cold-sky noise temperature, Nov 1973 - Mar 1974, 35 K."""
ANTENNA_NOISE_DB = 0.14
"""35 K antenna noise expressed as signal-strength noise, 0.14 dB 1-sigma."""

# --- DSS-14 AGC (Sections II and IV) ----------------------------------------
AGC_AVERAGING_S = 5.0
"""AGC voltages are averaged over 5-second intervals."""
AGC_TRANSIENT_MIN_S = 5.0
AGC_TRANSIENT_MAX_S = 10.0
"""Lag before and overshoot after a slew transient each last 5 to 10 s."""
VALID_DATA_PER_POINT_S = 150.0
"""About 2.5 minutes of valid data remain at each measurement point."""

# --- APS (Section II) ---------------------------------------------------------
POSITION_MODE_RESOLUTION_RAD = 0.125 * DEG
"""Position Mode command resolution, 0.125 deg."""
INCREMENTAL_STEP_RAD = 0.04 * DEG
"""Incremental Mode step, 0.04 deg."""
INCREMENTAL_MAX_STEPS = 1023
"""Largest Incremental Mode command: 1023 steps = 40.92 deg."""
SLEW_RATE_LOW_RAD_PER_S = 0.125 * DEG
SLEW_RATE_HIGH_RAD_PER_S = 1.0 * DEG
"""The two actuator slew rates, 0.125 deg/s and 1.0 deg/s."""
BOOM_MIN_RAD = 0.0 * DEG
BOOM_MAX_RAD = 255.0 * DEG
"""Boom actuator output-shaft range, 0 to 255 deg."""
DISH_MIN_RAD = -4.5 * DEG
DISH_MAX_RAD = 184.5 * DEG
"""Dish actuator output-shaft range, -4.5 to +184.5 deg."""
PRIMARY_DISH_LIMIT_RAD = 90.0 * DEG
"""Primary solution: dish < 90 deg; secondary: dish > 90 deg."""
ACTUATOR_BACKLASH_RAD = 0.16 * DEG
"""Actuator-internal backlash, 0.16 deg per axis (Section IV)."""
STRUCTURAL_BACKLASH_BOOM_RAD = 0.25 * DEG
STRUCTURAL_BACKLASH_DISH_RAD = 0.10 * DEG
"""Structural (actuator-external) backlash found in flight (Section V)."""
REVERSAL_EXTRA_STEPS = 4
"""Extra Incremental steps added at each reversal of direction (Fig. 5)."""
COARSE_POT_RESOLUTION_RAD = 2.0 * DEG
FINE_POT_RESOLUTION_RAD = 0.04 * DEG
"""Potentiometer telemetry resolution, coarse 2.0 deg and fine 0.04 deg."""

# --- Attitude control (Sections II and V) ------------------------------------
ALPHA_X_RAD = -60.0 * DEG
"""Clock angle of the spacecraft +X axis, alpha_x = -60 deg (Table 1)."""
LIMIT_CYCLE_DEADBAND_RAD = 0.25 * DEG
"""Attitude-control deadband, +-0.25 deg per axis."""
PITCH_YAW_TELEMETRY_RESOLUTION_RAD = 0.02 * DEG
ROLL_TELEMETRY_RESOLUTION_RAD = 0.03 * DEG
"""Celestial-sensor telemetry resolution: 0.02 deg pitch/yaw, 0.03 deg roll."""

# --- Calibration sequence (Section IV) ---------------------------------------
SLEW_CENTRE_SPACING_S = 180.0
"""Slews are on three-minute centres."""
CALIBRATION_DURATION_S = 40.0 * 60.0
"""A calibration takes about forty minutes."""
Z11_PRIOR_VARIANCE_DBM2 = 1.0
"""z11's variance is reset to 1.0 dBm^2 at every calibration (Section V)."""

# --- Mission (Table A1) -------------------------------------------------------
LAUNCH_UTC = "1973-11-03T05:45:00"
"""Launch, 1973 day 307 (3 November); 05:45 UTC."""
VENUS_ENCOUNTER_UTC = "1974-02-05T17:01:00"
"""Venus flyby, 1974 day 36 (5 February)."""
MERCURY_ENCOUNTER_UTC = "1974-03-29T20:47:00"
"""First Mercury flyby, 1974 day 88/89 (29 March)."""
VENUS_ENCOUNTER_DAY = 94.0
MERCURY_ENCOUNTER_DAY = 147.0
"""Encounters in days from launch, as Table A1 counts them."""
FLIP_FLOP_DAY = 111.0
"""Re-orientation from the primary to the secondary solution, day 111."""
PRIMARY_ONLY_UNTIL_DAY = 75.0
SECONDARY_ONLY_FROM_DAY = 135.0
"""Only the primary solution was possible up to day 75; only the secondary after 135."""

# --- Results the memo reports (for side-by-side comparison only) -------------
MEMO_ELLIPSE_3SIGMA_SEMIMAJOR_ARCMIN = {"a_priori": 130.0, "venus": 5.0, "mercury": 2.0}
MEMO_RESIDUAL_CALIBRATION_ERROR_DEG = {
    "a_priori": 1.65, 1: 0.44, 2: 0.24, 4: 0.16, 5: 0.16, 7: 0.10,
    8: 0.67, 9: 0.09, 10: 0.07, 11: 0.07,
}
MEMO_WORST_CASE_X_DEG = {
    "a_priori": 2.41, 1: 1.20, 2: 1.04, 4: 1.01, 5: 0.99, 7: 0.98,
    8: 1.55, 9: 0.95, 10: 0.93, 11: 0.87,
}
MEMO_WORST_CASE_S_DEG = {
    "a_priori": 3.87, 1: 2.66, 2: 2.44, 4: 2.43, 5: 2.42, 7: 2.46,
    8: 3.00, 9: 2.42, 10: 2.40, 11: 2.36,
}
MEMO_MERCURY_POINTING = {"samples": 78, "above_0p5_deg": 6, "above_0p7_deg": 0}
