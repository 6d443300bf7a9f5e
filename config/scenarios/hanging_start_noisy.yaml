# Not in the paper: start hanging straight down at rest, angle noise 1e-3 rad, 500 Hz control,
# +30 % mass in the plant only, and a torque pulse on joint 1 at t = 12 s.
name: hanging_start_noisy
description: hang at rest -> setpoint 2 -> a = 3.2; noise 1e-3 rad; 500 Hz; plant masses x 1.3
duration: 30.0
control_period: 0.002
time_mode: lockstep
initial_state: ["pi/2", 0.0, 0.0, 0.0, 0.0, 0.0]
setpoints:
  - {t: 0.0, theta: ["pi/4", "2*pi/4", "pi/2 - pi/4"]}
  - {t: 15.0, theta: ["pi/3.2", "2*pi/3.2", "pi/2 - pi/3.2"]}
plant:
  mass_scale: [1.3, 1.3, 1.3]
noise: {angle_sigma: 0.001, seed: 1}
disturbance: {torque: [20.0, 0.0], start: 12.0, end: 12.2}
