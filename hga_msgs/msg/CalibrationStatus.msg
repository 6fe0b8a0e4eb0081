# Progress of the calibration sequencer, for people and monitors.
# Published on /ground/calibration/status, reliable + transient_local.

uint8 PHASE_IDLE=0                # waiting for the next calibration window
uint8 PHASE_WAITING=1             # waiting for inputs (logged in message)
uint8 PHASE_SETUP=2               # set-up slews that take out backlash
uint8 PHASE_PATTERN=3             # slewing the box pattern, collecting AGC
uint8 PHASE_REDUCING=4            # finishing the calibration's estimate
uint8 PHASE_DONE=5                # the whole schedule is done
uint8 PHASE_PAUSED=6              # inputs lost (link outage); resumes by itself
uint8 PHASE_ACQUIRING=7           # no main lobe at the set-up point: Earth acquisition search
# A point degraded by a fault (link outage, APS restart) does not change the phase:
# the pattern goes on, and degraded_points below counts them.

std_msgs/Header header
uint64 sequence

uint8 phase
uint32 calibration_number         # Table A1 number of the current calibration
uint32 calibration_index          # 1-based position in the schedule
uint32 calibrations_total
uint32 point_index                # pattern point, 1-based (0 during set-up)
uint32 points_total
uint32 samples_accepted           # this calibration
uint32 samples_rejected           # this calibration
uint32 degraded_points
string message                    # human-readable detail (what it waits for, why degraded)
