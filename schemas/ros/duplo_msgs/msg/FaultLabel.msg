# A fault injected by `duplo-batch synth` into a simulated run: the ground truth the replay's
# failure labels are evaluated against (/gt/faults).

# Time the fault takes effect.
builtin_interfaces/Time stamp

# Index of the step in the executed plan (0-based).
uint32 step

# Name of the brick in the target spec the fault acts on.
string brick

# Failure mode, as replay names it (e.g. small_part_tilt, off_center_closure,
# inaccurate_stack, high_grasp_point, grasp_slip, incomplete_insertion, press_instability).
string mode

# Size of the fault in the mode's SI unit (metres for offsets, radians for tilts).
float64 magnitude

# Free-form detail (how the fault was drawn).
string detail
