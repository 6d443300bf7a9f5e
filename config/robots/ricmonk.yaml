# RicMonk: 3 links in series (hook arm 1 on the bar, passive; tail on Joint1; arm 2 on Joint3,
# coaxial with Joint1), 2 actuators, passive hook grippers.
# Repository dfki-ric-underactuated-lab/ricmonk (GitHub), commit
# 05b19cf011708f179049383e8507a8645fe1848c (2024-04-01), BSD-3-Clause. Sources of every number:
#   masses, CoMs, inertias, joint frames .... ricmonk.urdf = data/simulation_models/finalRicMonkCurrent.urdf
#       (SolidWorks export; link2 welds hook_2; Base and stick_0..2 are the fixed ladder; its
#       Joint2 and the hook1_hook2 transmission are commented out in the file)
#   actuated joints Joint1, Joint3 .......... ricmonk.urdf <transmission> hook1_tail, tail_hook2
#   torque limit 6.0 N m each ............... data/trajectories/direct_collocation/{BF,FB,ZB,ZF}/
#       hyperparameters_*.txt: tau_limit=6.0 (URDF effort="16": the motor's peak)
#   bar spacing 0.34 m ...................... hyperparameters_*.txt: ladder_distance=0.34; URDF
#       stick_1 / stick_2 at -0.34 / +0.34 m from stick_0 (the grasped bar)
#   viscous friction 0 ...................... no <dynamics> in the URDF (their Drake model has none)
#   swing durations (TVLQR-tracked) ......... data/trajectories/closed_loop/hyperparameters_*_tvlqr.txt,
#       "Trajectory duration(seconds)": ZB 2.923, ZF 3.662, BF 2.255, FB 2.048
#   hardware: 6 forward brachiations in 16.4 s; 15.19 J, cost of transport 0.276 ...
#       RicMonk paper (ICRA 2024) Table 1 and text, as collected in the suite's anchors note
#       (the repository's docs/index.md refers to Table 1, shown as an image)
name: ricmonk
urdf: ricmonk.urdf
gravity: 9.81
actuated: [Joint1, Joint3]
effort_limits: {Joint1: 6.0, Joint3: 6.0}
damping: {virtul_joint_hook_1: 0.0, Joint1: 0.0, Joint3: 0.0}
grippers: {grasping: hook_1, free: hook_2}
bars: [stick_0, stick_1, stick_2]
bar_spacing: 0.34
published:
  swing_duration_s: {ZB: 2.923, ZF: 3.662, BF: 2.255, FB: 2.048}
  energy_J: 15.19
  cost_of_transport: 0.276
# Our tuning for this robot (not from its source): each replaces a controller setting left at
# the paper's default (gains for 200 / 300 N m actuators); see docs/multidof.md.
controller:
  q_diag: [100.0, 1.0, 10.0, 1.0, 10.0, 1.0]       # hook, tail (Joint1), arm 2 (Joint3)
  r: 1.0
  rho: 1000.0
  stability_margin: 1.0                         # 1/s: the hook swing is barely controllable
                                                # (no diagonal Q moves its pole beyond -0.05 1/s;
                                                # A + alpha I does: docs/multidof.md)
  max_angle_error: 0.3                          # rad
  pd_kp: [10.0, 10.0]                           # N m / rad
  pd_kd: [1.0, 1.0]                             # N m s / rad
  integral_gain: [0.0, 0.0]                     # N m / (rad s): none (with 2.0 the slow hook
                                                # swing grows: docs/multidof.md)
  integral_limit: [0.5, 0.5]                    # N m
