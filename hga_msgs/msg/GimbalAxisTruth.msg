# Ground truth of one APS axis: the drive chain motor -> actuator-internal
# backlash -> output shaft -> structural backlash -> antenna (memo Sections
# IV-V).  Only inside GimbalTruth on /truth/aps.

float64 motor_rad                 # motor (commanded step) position, shaft units
float64 shaft_rad                 # true output-shaft angle (what the pots see, before null)
float64 antenna_rad               # true antenna angle after structural backlash
float64 internal_backlash_offset_rad    # shaft - motor
float64 structural_backlash_offset_rad  # antenna - shaft
int8 approach_side                # +1 last moved positive, -1 negative, 0 unknown
