# setpoint_2.yaml with the true plant stepped by MuJoCo (plant.engine: mujoco, MuJoCo's RK4 of
# the same planar tree; docs/multidof.md). Everything else as setpoint_2.yaml:
# Paper Sec. 5, setpoint 2: theta = [pi/a, 2 pi/a, pi/2 - pi/a] with a = 4.
# Starts 0.1 rad off the first setpoint on each angle, at rest (the paper does not say).
name: mujoco_setpoint_2
description: paper setpoint 2 on the MuJoCo plant
duration: 40.0            # [s] (paper: T = 40 s)
control_period: 0.001     # [s] (1 kHz)
sim_substeps: 1
time_mode: lockstep
setpoints:
  - {t: 0.0, theta: ["pi/4", "2*pi/4", "pi/2 - pi/4"]}
plant: {engine: mujoco}
