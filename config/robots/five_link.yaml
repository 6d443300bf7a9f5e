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
