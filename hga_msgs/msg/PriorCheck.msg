# Whether a calibration's data contradicted the prior it started from, and
# what the reduction did about it (hga_pointing.estimation.contradiction).
# All numbers are dimensionless counts or statistics.

bool contradicted
string[] reasons              # the cues that fired, one line each (empty: none)
string[] parameters           # the parameters the data moved furthest ("z1".."z11")
float64[11] whitened_shift    # (estimate - prior mean) / prior sigma, z1..z11
float64 shift_chi2            # shift test over the directions the pass observed
uint32 shift_dof              # how many directions it observed
float64 shift_p_value         # chi-square tail probability of shift_chi2
uint32 gated                  # samples beyond the innovation gate ...
uint32 pointing_samples       # ... of these
uint32 above_level            # samples above the prior's boresight level
uint32 misplaced              # samples below the main lobe where the solution puts the main lobe
uint32 no_main_lobe           # samples at the pattern points when none was in the main lobe
float64 inflation             # prior variance scale along the shift of the reported solution (1: none)
