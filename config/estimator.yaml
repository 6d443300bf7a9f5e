# Parameters of estimator_node (brachiation_estimator), generated from its declared defaults by
# scripts/gen_node_configs.py. Usage:
#   estimator_node --ros-args --params-file config/estimator.yaml
# Edit a copy to change values; bad values stop the node with a message naming them.
estimator_node:
  ros__parameters:
    theta: 10.0  # H-infinity level theta (0: the Kalman filter) [1/(units of W) (s^2/rad^2 with the default W)]
    W: [0.0, 1.0, 0.0, 1.0, 0.0, 1.0]  # diagonal of the error weight W (6) [-]
    Q: [1.0e-08, 1.0, 1.0e-08, 1.0, 1.0e-08, 1.0]  # diagonal of the continuous process-noise intensity Q (6) [rad^2/s, rad^2/s^3]
    R: [1.0e-06, 1.0e-06, 1.0e-06]  # diagonal of the angle-noise covariance R (3) [rad^2]
    P0: [0.01, 0.02, 0.01, 0.02, 0.01, 0.02]  # diagonal of the initial covariance (6) [rad^2, (rad/s)^2]
    x0: [1.5707963267948966, 0.0, 0.0, 0.0, 0.0, 0.0]  # initial estimate (see init_from_first_measurement) [rad, rad/s]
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
      torque_limits: [200.0, 300.0]  # actuator limits |T1|, |T2| (paper: 200, 300); every node clips to them [N*m]
    phi_method: "taylor2"  # discretization of the Jacobian: one of 'taylor2', 'expm' [-]
    substeps: 1  # RK4 substeps of the prediction [-]
    existence_margin: 0.1  # margin of the existence condition check [-]
    init_from_first_measurement: true  # start from the first measured angles with zero rates instead of x0 [-]
    rate: 1000.0  # 1/Ts, Ts being the loop's one sample period (the same for the simulator, the estimator and the controller of a run): the nominal measurement rate; a longer gap is predicted in steps of 1/rate [Hz]
    max_gap: 1.0  # a longer gap between measurements restarts the filter [s]
    max_stamp_jump: 10.0  # a measurement stamped further ahead of the last accepted one is refused (a wild stamp) [s]
    max_abs_angle: 100000.0  # physical range |theta_i| of a measured or estimated angle (unwrapped) [rad]
    max_abs_rate: 500.0  # physical range of an estimated rate; beyond it the estimate has diverged [rad/s]
    gate: 1000.0  # innovation gate on the Mahalanobis distance of the innovation; 0: no gate [-]
    gate_reset_count: 5  # this many gated measurements in a row restart the filter at the measurement [-]
    reanchor_count: 5  # this many consistent measurements in a row whose stamps disagree with the last accepted one re-anchor the filter on them [-]
    bias_time_constant: 0.0  # time constant of the angle-bias correction of the estimate (low-passed post-update residuals added to the angles); 0: off [s]
    realtime:
      priority: 50  # SCHED_FIFO priority of the node process's threads (its executor loop and the middleware's); 0: normal scheduling. Applied where the OS allows it (root, CAP_SYS_NICE or RLIMIT_RTPRIO > 0), else a warning; never in lockstep [-]
      lock_memory: true  # mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT): no page the process has used is ever swapped out (needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK, else a warning) [-]
      cpu: -1  # pin the process to this CPU (0-based); -1: no pinning [-]
