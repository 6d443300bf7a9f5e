# A short run for smoke tests and the quick demo: setpoint 1, step to a = 4 at 3 s.
name: short_demo
description: setpoint 1 then a = 4 at t = 3 s, 10 s in all
duration: 10.0
control_period: 0.001
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/5", "2*pi/5", "pi/2 - pi/5"]}
  - {t: 3.0, theta: ["pi/4", "2*pi/4", "pi/2 - pi/4"]}
