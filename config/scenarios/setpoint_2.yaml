# Paper Sec. 5, setpoint 2: theta = [pi/a, 2 pi/a, pi/2 - pi/a] with a = 4.
# Starts 0.1 rad off the first setpoint on each angle, at rest (the paper does not say).
name: setpoint_2
description: paper setpoint 2
duration: 40.0            # [s] (paper: T = 40 s)
control_period: 0.001     # [s] (1 kHz)
sim_substeps: 1
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/4", "2*pi/4", "pi/2 - pi/4"]}
