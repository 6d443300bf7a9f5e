# A 2-link brachiator of AcroMonk's size with uniform rods (our own numbers; AcroMonk itself is
# acromonk.yaml): the smallest model, passive pivot, one actuator.
name: two_link
chain:
  lengths: [0.314, 0.314]                       # m (AcroMonk's joint-to-joint distance)
  masses: [1.04, 0.63]                          # kg (AcroMonk's URDF bodies, rounded)
  damping: [0.0, 0.0]                           # N m s
  actuated: [false, true]
  effort_limits: [0.0, 3.0]                     # N m
gravity: 9.81
grippers: {grasping: pivot, free: tip}
bar_spacing: 0.34
# rest: a guess of the hanging pose (the chain is described along +e1, i.e. horizontal, at q = 0)
rest: [1.5707963267948966, 0.0]
# Our tuning for this robot (not from its source): each replaces a controller setting left at
# the paper's default (gains for 200 / 300 N m actuators); see docs/multidof.md.
controller:
  q_diag: [1000.0, 10.0, 10.0, 1.0]
  r: 1.0
  rho: 30.0
  max_angle_error: 0.3                          # rad
  pd_kp: [5.0]                                  # N m / rad
  pd_kd: [0.5]                                  # N m s / rad
  integral_gain: [2.0]                          # N m / (rad s)
  integral_limit: [0.5]                         # N m
