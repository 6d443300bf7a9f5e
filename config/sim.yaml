# Parameters of sim_node (brachiation_sim). Usage:
#   sim_node --ros-args --params-file config/sim.yaml
# Every value here equals the node's built-in default (test_sim_node.py checks that); edit a copy.
sim_node:
  ros__parameters:
    time_mode: realtime          # 'realtime' (wall timer) or 'lockstep' (one step per command)
    step_size: 0.001             # simulation step Ts [s] (1 kHz)
    substeps: 1                  # RK4 sub-steps per step
    # x(0) = [th1, th1_dot, th2, th2_dot, th3, th3_dot] [rad, rad/s]: 0.1 rad off setpoint 1
    initial_state: [0.7283185307179586, 0.0, 1.3566370614359173, 0.0, 1.042477796076938, 0.0]
    torque_limits: [200.0, 300.0]  # |T1|, |T2| [N*m] (the paper's ranges)
    command_timeout: 0.1         # older command -> zero torque [s]
    angle_noise_sigma: 0.0       # Gaussian noise on published angles [rad]
    seed: 0                      # noise seed
    publish_ground_truth: true   # ground_truth/joint_states (evaluation only)
    lockstep_resend_period: 0.2  # lockstep: re-send the last measurement while waiting [s]
    disturbance:                 # external torque on [T1, T2] for start <= t < end
      torque: [0.0, 0.0]         # [N*m]
      start: 0.0                 # [s]
      end: 0.0                   # [s]
    plant:                       # the TRUE robot (may differ from the controller's model)
      m1: 1.0                    # [kg]
      m2: 1.0
      m3: 0.5
      l1: 1.0                    # [m]
      l2: 1.0
      l3: 0.5
      I1: 0.0                    # [kg*m^2]; 0 = uniform rod m*l^2/12
      I2: 0.0
      I3: 0.0
      b1: 0.1                    # viscous friction [N*m*s]
      b2: 0.1
      b3: 0.1
      g: 9.81                    # [m/s^2]
      inertia_scale: [1.0, 1.0, 1.0]  # factors on I1..I3 (Table 2 study: 1.0 ... 1.6)
      mass_scale: [1.0, 1.0, 1.0]     # factors on m1..m3
