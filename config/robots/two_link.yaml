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
