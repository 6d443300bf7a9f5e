# AcroMonk: 2 links (hook arm hanging from the bar, passive; second arm on the one actuator).
# Repository dfki-ric-underactuated-lab/acromonk (GitHub), commit
# ea0b53d2ac50cf6ac2939ffa207c0790be5f3baa (2023-08-25), BSD-3-Clause. Sources of every number:
#   masses, CoMs, inertias, joint frames .... acromonk.urdf = data/simulation_models/acromonk.urdf
#       (SolidWorks export; link_2 welds hook_2 and IMU; Base and the sticks are the fixed ladder)
#   actuated joint joint_1 .................. acromonk.urdf <transmission name="elbow_trans">
#   torque limit 3.0 N m .................... data/trajectories/direct_collocation/{BF,FB,ZB,ZF}/
#       hyperparameters_*.txt: tau_limit=3.0 (the URDF's effort="16" is the motor's peak, not what
#       their trajectories use)
#   bar spacing 0.34 m ...................... hyperparameters_*.txt: ladder_distance=0.34; URDF
#       stick_1 / stick_2 at -0.34 / +0.34 m from the grasped bar (Base origin)
#   viscous friction 0 ...................... the URDF has no <dynamics>: their Drake simulation
#       (and so their trajectories) has none; ours follows
#   swing durations (TVLQR-tracked) ......... data/trajectories/closed_loop/hyperparameters_*_tvlqr.txt,
#       "Trajectory duration(seconds)": BF 1.910, FB 2.567, ZB 2.409, ZF 3.010
#   hardware: 5 consecutive swings in 11.3-15.3 s; 8.95 J, cost of transport 0.336 .......
#       RicMonk paper (ICRA 2024) Table 1 / AcroMonk paper, as collected in the suite's
#       anchors note (the repository shows Table 1 only as an image)
name: acromonk
urdf: acromonk.urdf
gravity: 9.81
actuated: [joint_1]
effort_limits: {joint_1: 3.0}
damping: {virtul_joint_hook_1: 0.0, joint_1: 0.0}
grippers: {grasping: hook_1, free: hook_2}
bars: [Base, stick_1, stick_2]
bar_spacing: 0.34
published:
  swing_duration_s: {BF: 1.910, FB: 2.567, ZB: 2.409, ZF: 3.010}
  energy_J: 8.95
  cost_of_transport: 0.336
# Our tuning for this robot (not from its source): each replaces a controller setting left at
# the paper's default (gains for 200 / 300 N m actuators); see docs/multidof.md.
controller:
  q_diag: [1000.0, 10.0, 10.0, 1.0]                # hook angle, rate, elbow angle, rate
  r: 1.0
  rho: 30.0
  max_angle_error: 0.3                          # rad
  pd_kp: [5.0]                                  # N m / rad
  pd_kd: [0.5]                                  # N m s / rad
  integral_gain: [2.0]                          # N m / (rad s)
  integral_limit: [0.5]                         # N m
