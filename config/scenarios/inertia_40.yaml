# Paper Table 2: +40 % on the plant's I1, I2, I3 only (estimator and controller keep the nominal
# model), on setpoint 3 (a = 3.5; the paper does not say which setpoint its Table 2 used: its 0 % row is
# closest to its setpoint-3 row of Table 1).
name: inertia_40
description: setpoint 3 with plant inertias x 1.4
duration: 40.0
control_period: 0.001
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/3.5", "2*pi/3.5", "pi/2 - pi/3.5"]}
plant:
  inertia_scale: [1.4, 1.4, 1.4]
