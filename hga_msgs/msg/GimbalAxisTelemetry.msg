# Telemetry of one APS actuator (boom or dish), as the ground receives it.
# Potentiometers are geared to the actuator output shaft (memo Section II);
# readings include the pot null offset (z7 boom, z9 dish).

uint8 MODE_IDLE=0
uint8 MODE_POSITION=1             # Position Mode, 0.125 deg resolution
uint8 MODE_INCREMENTAL=2          # Incremental Mode, 0.04 deg steps

float64 coarse_rad                # coarse pot, 2.0 deg resolution
float64 fine_rad                  # fine pot, 0.04 deg resolution, wraps over its span
float64 angle_rad                 # combined angle: coarse resolves the fine pot's wrap
uint8 mode                        # mode of the last accepted command
bool moving                       # true while a slew runs
float64 target_rad                # commanded target as telemetered (shaft frame)
