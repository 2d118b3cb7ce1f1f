# One transition of the robot's pick-and-place execution state machine, published on
# /assembly/event at every transition.
#
# A run is: PLAN once at the start; per planned brick, PERCEIVE, then the cycle
# PREGRASP, DESCENDTOGRASP, GRASP, LIFT, PREPLACE, DESCENDTOPLACE, RELEASE, RETREAT
# (a local retry repeats part of the cycle with attempt + 1); DONE or FAILED at the end.

string STATE_PLAN="PLAN"
string STATE_PERCEIVE="PERCEIVE"
string STATE_PREGRASP="PREGRASP"
string STATE_DESCENDTOGRASP="DESCENDTOGRASP"
string STATE_GRASP="GRASP"
string STATE_LIFT="LIFT"
string STATE_PREPLACE="PREPLACE"
string STATE_DESCENDTOPLACE="DESCENDTOPLACE"
string STATE_RELEASE="RELEASE"
string STATE_RETREAT="RETREAT"
string STATE_DONE="DONE"
string STATE_FAILED="FAILED"

string RESULT_OK="ok"
string RESULT_RETRY="retry"
string RESULT_FAILED="failed"

# Time of the transition.
builtin_interfaces/Time stamp

# Index of the step in the executed plan (0-based).
uint32 step

# Name of the brick in the target spec (empty for PLAN, DONE and FAILED).
string brick

# The state entered: one of the STATE_* values above.
string state

# 1 for the first try of a step, then +1 per local retry.
uint32 attempt

# Outcome of the state: one of the RESULT_* values above (ok, retry, failed).
string result

# Free-form detail (reason of a failure, planner message, ...).
string detail
