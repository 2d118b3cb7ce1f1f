# Ground-truth poses of every brick of a run at one instant, written by `duplo-batch synth`
# on /gt/bricks.

# Time of the state; frame_id is base (the robot base), the frame of every pose below.
std_msgs/Header header

# One entry per brick of the target spec, in the spec's order.
BrickState[] bricks
