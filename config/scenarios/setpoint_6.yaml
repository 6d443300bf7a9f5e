# Paper Sec. 5, setpoint 6: theta = [pi/a, 2 pi/a, pi/2 - pi/a] with a = 4.2 then 2.6 (step at T/2 = 20 s).
# Starts 0.1 rad off the first setpoint on each angle, at rest (the paper does not say).
name: setpoint_6
description: paper setpoint 6 (setpoints 6-7 are garbled in the paper; see README)
duration: 40.0            # [s] (paper: T = 40 s)
control_period: 0.001     # [s] (1 kHz)
sim_substeps: 1
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/4.2", "2*pi/4.2", "pi/2 - pi/4.2"]}
  - {t: 20.0, theta: ["pi/2.6", "2*pi/2.6", "pi/2 - pi/2.6"]}
