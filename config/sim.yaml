# Parameters of sim_node (brachiation_sim), generated from its declared defaults by
# scripts/gen_node_configs.py. Usage:
#   sim_node --ros-args --params-file config/sim.yaml
# Edit a copy to change values; bad values stop the node with a message naming them.
sim_node:
  ros__parameters:
    time_mode: "realtime"  # how simulated time advances: 'realtime' (a wall timer steps the plant every step_size) or 'lockstep' (one step per received command): one of 'realtime', 'lockstep' [-]
    step_size: 0.002  # Ts, the loop's one sample period (the same for the simulator, the estimator and the controller of a run): each step integrates the plant over Ts with the held torque [s]
    substeps: 1  # RK4 sub-steps per step (zero-order hold) [-]
    initial_state: [0.7283185307179586, 0.0, 1.3566370614359173, 0.0, 1.042477796076938, 0.0]  # x(0) = [th1, th1_dot, th2, th2_dot, th3, th3_dot] (another robot: 2N entries; default 0.1 rad off its rest) [rad, rad/s]
    command_timeout: 0.1  # a command older than this is stale: the actuators fall back to the damping-only torque of stale_damping (real time) [s]
    angle_noise_sigma: 0.0  # standard deviation of the Gaussian noise on the published angles [rad]
    seed: 0  # seed of the measurement noise (reset restarts the same sequence) [-]
    disturbance:
      torque: [0.0, 0.0]  # external torque added to [T1, T2] (one per actuator) after the limits (a matched input disturbance) [N*m]
      start: 0.0  # disturbance on from this simulated time [s]
      end: 0.0  # disturbance off from this simulated time [s]
      pulses: [0.0]  # Gaussian torque pulses, a flat list of [joint (1|2), centre, width (std. dev.), amplitude] per pulse, added after the limits; [0.0]: none [-, s, s, N*m]
    max_command: 1000.0  # a command with a larger |T_i| is rejected as corrupt (up to it, commands are clipped to the torque limits); >= the torque limits [N*m]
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
    plant:
      mass_scale: [1.0, 1.0, 1.0]  # true plant: factors on m1, m2, m3 (the estimator and the controller keep the model) [-]
      inertia_scale: [1.0, 1.0, 1.0]  # true plant: factors on I1, I2, I3 (e.g. 1.6 = +60 %) [-]
      length_scale: [1.0, 1.0, 1.0]  # true plant: factors on l1, l2, l3 (inertias scale by the square) [-]
      friction_scale: [1.0, 1.0, 1.0]  # true plant: factors on b1, b2, b3 [-]
      torque_limit_scale: [1.0, 1.0]  # true plant: factors on the actuator limits |T1|, |T2| (the nodes keep the model) [-]
      engine: "rk4"  # what steps the true plant: 'rk4' (our model, classic RK4) or 'mujoco' (the same robot from the same description, stepped by MuJoCo's RK4; no bars): one of 'rk4', 'mujoco' [-]
    actuator:
      torque_noise_sigma: 0.0  # standard deviation of the Gaussian torque noise on T1, T2, drawn each step (seeded by seed) [N*m]
      time_constant: 0.0  # first-order lag of the actuators between command and torque; 0: none [s]
      response_gain: 1.0  # k of u <- u_prev + k (u_cmd - u_prev) each step (1: the command at once) [-]
    sensor:
      delay: 0.0  # the sensor returns the angles of t - delay [s]
    hybrid:
      bars: [0.0]  # hybrid plant: world positions of the bars, a flat list [x0, y0, x1, y1, ...]; gripper A starts on bar 0, whose position is the model pivot; [0.0]: no bars (the one-pivot plant) [m]
      capture_radius: 0.03  # hybrid plant: a closed free gripper catches a bar within this distance [m]
    stale_damping: [20.0, 20.0]  # stale command (real time, older than command_timeout): the actuators apply T_i = -c_i dth_i (clipped to the limits); 0: zero torque [N*m*s/rad]
    fault:
      dropout: [0.0, 0.0]  # fault: [start, duration] of a measurement dropout (the sensor has no value: empty positions published) [s]
      stuck_sensor: [0.0, 0.0]  # fault: [start, duration] of a stuck sensor (it repeats the window's first sample) [s]
      noise_spikes: [0.0, 0.0, 0.1, 0.0]  # fault: [start, duration, period, amplitude]: every period one sample off by +-amplitude on every angle (alternating sign) [s, s, s, rad]
      actuator2_zero: [0.0, 0.0]  # fault: [start, duration] of actuator 2 stuck at zero torque [s]
    publish_ground_truth: true  # publish ground_truth/joint_states [-]
    ground_truth:
      rate: 0.0  # ground_truth/joint_states per second of simulated time, on the grid k / rate; 0: every step (what the analysis of a bag needs) [Hz]
    diagnostics:
      rate: 1.0  # /diagnostics per second of wall time [Hz]
    catch_up_steps: 50  # real time: the plant is locked to the wall clock; a timer callback steps it as many whole steps as the wall time since the last one asks (late steps, counted), at most this many; beyond, the backlog is dropped (dropped steps, counted: the plant falls behind). 1: one step per callback (the plant falls behind whenever a callback is late) [-]
    hold_until_first_command: true  # realtime: keep the plant at its initial state (published with advancing stamps, not integrated) until the first command arrives, like a robot on its stand [-]
    autostart: true  # start stepping at once (false: wait for the ~/start service) [-]
    end_time: 0.0  # stop stepping at this simulated time; 0: never [s]
    lockstep_resend_period: 0.2  # lockstep: re-send the last measurement while no command came [s]
    realtime_warn_factor: 0.9  # real time: warn when the achieved real-time factor over a second falls below this [-]
    markers:
      enabled: true  # publish the robot as a MarkerArray on robot_markers [-]
      rate: 30.0  # marker arrays per second of simulated time [Hz]
      trail_duration: 2.0  # length of the free gripper's trail in the markers; 0: none [s]
    realtime:
      priority: 50  # SCHED_FIFO priority of the node process's threads (its executor loop and the middleware's); 0: normal scheduling. Applied where the OS allows it (root, CAP_SYS_NICE or RLIMIT_RTPRIO > 0), else a warning; never in lockstep [-]
      lock_memory: true  # mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT): no page the process has used is ever swapped out (needs CAP_IPC_LOCK or an unlimited RLIMIT_MEMLOCK, else a warning) [-]
      cpu: -1  # pin the process to this CPU (0-based); -1: no pinning [-]
