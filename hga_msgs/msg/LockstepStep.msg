# One step of lockstep sim time, published by mission_clock on /lockstep/step
# (reliable, transient_local, keep_last 1: a node that joins late gets the current step).
#
# A participant runs the step once every message its inputs carry, counted in
# `channels`/`sent`, has reached it (the causal barrier: whatever any node sent
# up to the end of the previous step), then answers on /lockstep/ack.

# The step's sim time, s since launch, exactly (the nodes step their models to it).
float64 time_s
# The same time as a stamp (to the nanosecond, as /clock carries it); answers echo it.
builtin_interfaces/Time stamp
# 1 for the first step of this clock, +1 per step (a jump is one step).
uint64 index
# Sim-time step that follows unless the ground asks for a jump, s.
float64 step_s
# Per channel (a topic name, or a service/action name with /goal, /result,
# /request), the number of messages the participants have sent on it
# through the end of the previous step, summed over every sender.
string[] channels
uint64[] sent
