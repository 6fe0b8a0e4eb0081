# A participant's answer to /lockstep/step, on /lockstep/ack
# (reliable, transient_local, keep_last 1 per node).
#
# A node takes part in lockstep by answering: mission_clock learns the
# participants from these messages, and holds the next step until each one
# has answered the current one.

# The node's fully qualified name.
string node
# Changes when the node restarts (the clock then counts its messages afresh).
string instance
# The step done: the stamp of the LockstepStep it answers, s since launch.
builtin_interfaces/Time stamp
# true: the node leaves lockstep (a clean stop); the clock stops waiting for it.
bool leaving
# The sim time, s since launch, the node asks the next step to jump to (the
# ground, over the cruise); NaN: none.  A jump to no later than the next step
# is not one.
float64 jump_to_s
# Per channel, the messages this node has sent on it since it started
# (see LockstepStep.channels).
string[] channels
uint64[] sent
