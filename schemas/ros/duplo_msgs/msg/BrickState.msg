# The state of one brick of a run: ground truth written by `duplo-batch synth` on /gt/bricks
# (inside a BrickStateArray), one entry per brick of the target spec.

string ATTACHED_PICK="pick"
string ATTACHED_GRIPPER="gripper"
string ATTACHED_ASSEMBLY="assembly"
string ATTACHED_LOOSE="loose"

# Name of the brick in the target spec.
string name

# Brick type from the catalog, e.g. brick_2x4.
string type

# Colour name from the catalog.
string color

# Pose of the brick's body centre (its box without studs, z up through the studs, x along its
# first stud count) in the frame of the enclosing header (base). Metres.
geometry_msgs/Pose pose

# What holds the brick: one of the ATTACHED_* values above (on the pick plate, in the
# gripper, pressed into the assembly, or lying loose).
string attached_to
