# Contact state of the hybrid plant (brachiation_sim/sim_node with hybrid.bars), published with
# every joint_states sample. Which gripper holds which bar is part of the plant's state; the
# joint angles on joint_states are in the frame of the gripper the model hangs from (`holding`,
# also in joint_states' header.frame_id: "gripper_a" / "gripper_b"; docs/brachiation.md).

std_msgs/Header header              # stamp: simulated time of the state

uint8 STATUS_HANGING=0              # one gripper holds: the model hangs from `holding`
uint8 STATUS_DOUBLE_SUPPORT=1       # both hold: links 1 and 2 fixed, the passive link swings
uint8 STATUS_FALL=2                 # no gripper holds: the robot fell (terminal, plant frozen)
uint8 status                        # one of STATUS_*
bool fallen                         # status == STATUS_FALL

string holding                      # "A" or "B": the gripper the model hangs from
int32 NO_BAR=-1
int32 bar_a                         # index of the bar gripper A holds, NO_BAR when none
int32 bar_b                         # index of the bar gripper B holds, NO_BAR when none
bool closed_a                       # commanded grip of A (true: closed)
bool closed_b                       # commanded grip of B (true: closed)
float64[2] pivot                    # world (x, y) of the bar the model hangs from [m]
float64[2] free_gripper             # world (x, y) of the other gripper [m]
uint32 catches                      # catches since the start (count)
uint32 handovers                    # hand-overs since the start: the frame changed this often

uint8 EVENT_NONE=0
uint8 EVENT_CATCH=1                 # a closed free gripper caught a bar (rigid impact)
uint8 EVENT_RELEASE=2               # a holding gripper opened
uint8 EVENT_FALL=3                  # the last holding gripper opened
uint8 last_event                    # one of EVENT_*, the latest so far
string last_event_gripper           # "A" or "B" ("" before any event)
int32 last_event_bar                # the bar caught or released (NO_BAR before any event)
float64 last_event_time             # [s] simulated time of the latest event
float64 last_impact_loss            # [J] kinetic energy lost at the latest catch
float64 total_impact_loss           # [J] kinetic energy lost at all catches
