# Parameters of state_machine_node (brachiation_planner), generated from its declared defaults by
# scripts/gen_node_configs.py. Usage:
#   state_machine_node --ros-args --params-file config/state_machine.yaml
# Edit a copy to change values; bad values stop the node with a message naming them.
state_machine_node:
  ros__parameters:
    hybrid:
      bars: [0.0]  # world positions of the bars, a flat list [x0, y0, x1, y1, ...] (the simulator's hybrid.bars); gripper A starts on bar 0; [0.0]: none, the node idles [m]
    cache_dir: ""  # directory of the disk cache of collocation plans; '': in memory only [-]
    planner:
      method: "collocation"  # 'collocation' (direct collocation, SLSQP) or 'quasi_static' (through passive equilibria): one of 'collocation', 'quasi_static' [-]
      duration: 1.6  # swing time T (collocation) [s]
      nodes: 31  # collocation nodes N [-]
      approach_speed: 0.05  # largest free-gripper speed at the bar [m/s]
      rate_limit: 4.0  # |joint rate| bound at every node [rad/s]
      torque_fraction: 0.8  # |T_j| <= this fraction of the torque limit (headroom for the feedback) [-]
      quasi_static_duration: 6.0  # swing time of the quasi-static path [s]
      quasi_static_nodes: 121  # samples of the quasi-static path [-]
      model:
        m1: 1.0  # mass of link 1 [kg]
        m2: 1.0  # mass of link 2 [kg]
        m3: 0.5  # mass of link 3 (the passive body) [kg]
        l1: 1.0  # length of link 1 (gripper pivot to joints 2, 3) [m]
        l2: 1.0  # length of link 2 [m]
        l3: 0.5  # length of link 3 (<= l1, l2) [m]
        I1: 0.0  # inertia of link 1 about its CoM; 0: uniform rod m1*l1^2/12 [kg*m^2]
        I2: 0.0  # inertia of link 2 about its CoM; 0: uniform rod m2*l2^2/12 [kg*m^2]
        I3: 0.0  # inertia of link 3 about its CoM; 0: uniform rod m3*l3^2/12 [kg*m^2]
        b1: 0.1  # viscous friction of joint 1 [N*m*s]
        b2: 0.1  # viscous friction of joint 2 [N*m*s]
        b3: 0.1  # viscous friction of joint 3 (passive) [N*m*s]
        g: 9.81  # gravitational acceleration (along -y) [m/s^2]
        torque_limits: [200.0, 300.0]  # actuator limits |T1|, |T2| (paper: 200, 300; another robot: one per actuator, the default standing for its own); every node clips to them [N*m]
        robot: "paper"  # the robot: 'paper' (these m1..g), a shipped one ('acromonk', 'ricmonk', 'two_link', 'five_link') or a path to a .yaml description or a planar .urdf (then m1..g are not used) [-]
