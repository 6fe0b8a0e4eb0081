# Gimbal compensation and calibration accuracy after a calibration
# (memo Figs. 9-11).  Published on /ground/calibration/correction,
# reliable + transient_local.

uint8 SOLUTION_PRIMARY=0          # dish < 90 deg
uint8 SOLUTION_SECONDARY=1        # dish > 90 deg

std_msgs/Header header
uint64 sequence

uint32 calibration_number
float64 days_from_launch          # geometry at which it is evaluated
uint8 solution
float64 boom_compensation_rad     # compensated - nominal boom command (Fig. 9)
float64 dish_compensation_rad     # compensated - nominal dish command (Fig. 9)
float64 sigma_dish_rad            # 1-sigma calibration accuracy, dish direction (Fig. 10)
float64 sigma_cross_dish_rad      # 1-sigma calibration accuracy, cross-dish direction
float64 ellipse_semimajor_1sigma_rad  # 1-sigma error ellipse (Fig. 11)
float64 ellipse_semiminor_1sigma_rad
float64 ellipse_orientation_rad   # semi-major axis from the cross-dish axis toward dish
float64 worst_case_x_rad          # worst-case X-band pointing (Table 4 total)
float64 worst_case_s_rad          # worst-case S-band pointing (Table 4 total)
