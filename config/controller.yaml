# Parameters of controller_node (brachiation_control), generated from its declared defaults by
# scripts/gen_node_configs.py. Usage:
#   controller_node --ros-args --params-file config/controller.yaml
# Edit a copy to change values; bad values stop the node with a message naming them.
controller_node:
  ros__parameters:
    controller_type: "hinf"  # 'hinf' (the paper), 'lqr' (fixed gain at the setpoint) or 'pd' (PD + gravity)
    q_diag: [30000.0, 1.0, 10000.0, 0.3, 100.0, 1.0]  # diagonal of Q, state order [th1, th1_dot, th2, th2_dot, th3, th3_dot]
    r: 0.01  # control weight r of the Riccati equation [-]
    rho: 30.0  # attenuation level rho [-]
    torque_limits: [200.0, 300.0]  # limits |T1|, |T2| [N*m]
    use_feedforward: true  # add u_d, the torque that holds the setpoint at rest
    linearize_at: "setpoint_torque"  # u* of the linearization: 'last_control' (paper) or 'setpoint_torque'
    pd_kp: [300.0, 150.0]  # PD controller: Kp of joints 1, 2 [N*m/rad]
    pd_kd: [40.0, 15.0]  # PD controller: Kd of joints 1, 2 [N*m*s/rad]
    rho_raise_factor: 2.0  # failed solve: retry this tick with rho * factor^k [-]
    rho_max_raises: 4  # retries per tick [-]
    nk_max_iter: 6  # Newton-Kleinman iterations before the Schur fallback [-]
    warm_start: true  # Newton-Kleinman fast path warm-started from the last P (false: Schur)
    check_stabilizing: true  # also require A - S P Hurwitz (the stabilizing ARE solution) when verifying P
    max_angle_error: 0.05  # feedback sees the angle error scaled to at most this norm; 0: no limit (the paper) [rad]
    integral_gain: [1500.0, 750.0]  # integral action on the errors of joints 1, 2 (our addition; [0, 0]: the paper) [N*m/(rad*s)]
    integral_limit: [50.0, 50.0]  # anti-windup bound on the integral torque of joints 1, 2 [N*m]
    wrap_angles: true  # wrap angle errors to [-pi, pi) (false: x - x_d literally, as the paper)
    tick_mode: "timer"  # 'timer' (real time at rate) or 'on_estimate' (lockstep)
    rate: 1000.0  # tick rate in timer mode, and 1/Ts of the integral action (set it to the estimate rate in on_estimate mode) [Hz]
    estimate_timeout: 0.05  # older estimate: zero torque (timer mode) [s]
    estimate_input: "state_estimate"  # 'state_estimate' (brachiation_msgs) or 'joint_state' (sensor_msgs)
    setpoint_policy: "warn"  # setpoint off the passive equilibrium: 'warn' (accept) or 'reject'
    use_default_setpoint: true  # track default_setpoint until a setpoint is received (false: zero torque)
    default_setpoint: [0.6283185307179586, 1.2566370614359172, 0.9424777960769379]  # setpoint until one is received [rad] (default: the paper setpoint 1)
    model:
      m1: 1.0  # mass of link 1 [kg]
      m2: 1.0  # mass of link 2 [kg]
      m3: 0.5  # mass of link 3 [kg]
      l1: 1.0  # length of link 1 [m]
      l2: 1.0  # length of link 2 [m]
      l3: 0.5  # length of link 3 [m]
      I1: 0.0  # inertia about the CoM of link 1 [kg*m^2 (0: uniform rod m*l^2/12)]
      I2: 0.0  # inertia about the CoM of link 2 [kg*m^2 (0: uniform rod m*l^2/12)]
      I3: 0.0  # inertia about the CoM of link 3 [kg*m^2 (0: uniform rod m*l^2/12)]
      b1: 0.1  # viscous friction of joint 1 [N*m*s]
      b2: 0.1  # viscous friction of joint 2 [N*m*s]
      b3: 0.1  # viscous friction of joint 3 [N*m*s]
      g: 9.81  # gravitational acceleration [m/s^2]
      inertia_scale: [1.0, 1.0, 1.0]  # factors on I1, I2, I3 (e.g. 1.6 = +60 %) [-]
      mass_scale: [1.0, 1.0, 1.0]  # factors on m1, m2, m3 [-]
