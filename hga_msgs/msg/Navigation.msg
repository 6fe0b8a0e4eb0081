# Ground orbit-determination product (memo Section III): the spacecraft-Earth
# direction and the roll-reference star cone angle beta_s.  Published by the
# navigation node on /ground/navigation (reliable, transient_local).

std_msgs/Header header            # stamp: sim time of validity; frame_id: "celestial_abc"
uint64 sequence

float64 days_from_launch          # days since 1973-11-03 (Table A1)
float64[3] earth_unit_a           # nu_E: spacecraft-Earth unit vector in frame A (Fig. 4: c = roll axis to Sun)
float64 beta_s_rad                # Canopus cone angle, Eq. 7
float64 earth_range_m             # spacecraft-Earth distance
float64 sun_distance_m            # spacecraft-Sun distance
float64 earth_cone_rad            # cone angle of Earth from +roll axis (Fig. 4)
float64 earth_clock_rad           # clock angle of Earth (Fig. 4)
float64 predicted_x_level_dbm     # predicted X-band boresight level at DSS-14 (z11 prior centre)
