# A 5-link serial brachiator (our own geometry, no hardware behind it): proof that the model is
# generic. Uniform rods (I = m l^2 / 12), the pivot joint passive like AcroMonk's and RicMonk's,
# joints 2, 3 and 5 actuated, joint 4 passive; masses and lengths of RicMonk's order.
name: five_link
chain:
  lengths: [0.30, 0.25, 0.20, 0.20, 0.15]       # m
  masses: [0.60, 0.50, 0.40, 0.30, 0.20]        # kg
  damping: [0.01, 0.01, 0.01, 0.01, 0.01]       # N m s
  actuated: [false, true, true, false, true]
  effort_limits: [0.0, 6.0, 6.0, 0.0, 6.0]      # N m
gravity: 9.81
grippers: {grasping: pivot, free: tip}
bar_spacing: null
# rest: a guess of the hanging pose (the chain is described along +e1, i.e. horizontal, at q = 0)
rest: [1.5707963267948966, 0.0, 0.0, 0.0, 0.0]
# Our tuning for this robot: each replaces a controller setting left at the paper's default
# (gains for 200 / 300 N m actuators); see docs/multidof.md.
controller:
  q_diag: [10.0, 1.0, 10.0, 0.1, 10.0, 0.1, 10.0, 1.0, 10.0, 0.1]
  r: 10.0
  rho: 1000.0                                   # rho = 30 has no solution of the shifted equation
  stability_margin: 1.5                         # 1/s: the pivot swing is barely controllable
                                                # (open loop -0.0055 +- 3.7j 1/s; docs/multidof.md)
  max_angle_error: 0.3                          # rad
  pd_kp: [10.0, 10.0, 10.0]                     # N m / rad
  pd_kd: [1.0, 1.0, 1.0]                        # N m s / rad
  integral_gain: [0.0, 0.0, 0.0]                # N m / (rad s): none (2.0 slows the settling
                                                # 8x: 6e-4 rad left after 8 s, 4e-5 without)
  integral_limit: [0.5, 0.5, 0.5]               # N m
