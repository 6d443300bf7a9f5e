# setpoint_5.yaml with the true plant stepped by MuJoCo (plant.engine: mujoco, MuJoCo's RK4 of
# the same planar tree; docs/multidof.md). Everything else as setpoint_5.yaml:
# Paper Sec. 5, setpoint 5: theta = [pi/a, 2 pi/a, pi/2 - pi/a] with a = 2.6 then 5 (step at T/2 = 20 s).
# Starts 0.1 rad off the first setpoint on each angle, at rest (the paper does not say).
name: mujoco_setpoint_5
description: paper setpoint 5 on the MuJoCo plant
duration: 40.0            # [s] (paper: T = 40 s)
control_period: 0.001     # [s] (1 kHz)
sim_substeps: 1
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/2.6", "2*pi/2.6", "pi/2 - pi/2.6"]}
  - {t: 20.0, theta: ["pi/5", "2*pi/5", "pi/2 - pi/5"]}
plant: {engine: mujoco}
