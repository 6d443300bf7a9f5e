# Open or close one gripper of the hybrid plant (to brachiation_sim/sim_node, gripper_commands).
# Closing the free gripper within the capture radius of a bar catches it; opening the gripper the
# model hangs from while the other holds hands the model over; opening the only holding gripper
# is a fall (reported on gripper_states, not refused).

std_msgs/Header header              # stamp: informational (applied on receipt)
string gripper                      # "A" or "B"
bool closed                         # true: close (grip), false: open (release)
