# The paper's 3-link brachiation robot (Rigatos et al., Multi-DOF Brachiation Robots), the suite's
# reference: 3 links, 2 actuators, links 2 and 3 both hinged at the distal end of link 1.
# Every number comes from brachiation_model.RobotParams' defaults; where they come from:
#   m = (1, 1, 0.5) kg, l = (1, 1, 0.5) m ........ paper Sec. 5 ("indicative values"), /work/shared/paper.md
#   torque limits 200, 300 N m ................... paper Sec. 5 ([v1min, v1max] = [-200, 200], [-300, 300])
#   inertias m l^2 / 12 (uniform rods) ........... ours: the paper names I1..I3 but gives no values
#   viscous friction b = 0.1 N m s each .......... ours: the paper names b1..b3 but gives no values
#   g = 9.81 m/s^2 ............................... standard gravity
# The URDF is generated from those parameters (brachiation-urdf); do not edit it by hand.
name: paper
urdf: ../brachiation.urdf
gravity: 9.81
actuated: [joint1, joint2]            # URDF: effort > 0 (joint3: effort 0, passive)
# The free gripper is the tip of link 2, which has no URDF frame: a site l2 = 1 m along link 2
# (planar offset from link2's frame origin, the elbow, at q = 0).
sites: {gripper: {link: link2, offset: [1.0, 0.0]}, tail: {link: link3, offset: [0.5, 0.0]}}
grippers: {grasping: link1, free: gripper}
bar_spacing: null                     # the paper has no ladder (our planner chooses one)
