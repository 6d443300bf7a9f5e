# Not tuned for: hanging start at rest, then 4 random passive-equilibrium setpoints
# (theta1 in [0.4, 1.4], theta2 in [-1.5, 2.2], theta3 = pi/2 - theta1; Python random.Random(2026)),
# 20 s each, 500 Hz control, angle noise 1e-3 rad, plant +30 % mass (the controller and the
# estimator keep the nominal model).
name: robust_mass30
description: hanging start, 4 random setpoints, 500 Hz, noise 1e-3 rad, plant +30 % mass
duration: 80.0
control_period: 0.002
sim_substeps: 2
time_mode: lockstep
initial_state: ["pi/2", 0.0, 0.0, 0.0, 0.0, 0.0]
setpoints:
  - {t: 0.0, theta: [0.519, 0.359, "pi/2 - 0.519"]}
  - {t: 20.0, theta: [0.912, 1.682, "pi/2 - 0.912"]}
  - {t: 40.0, theta: [0.503, -0.674, "pi/2 - 0.503"]}
  - {t: 60.0, theta: [1.001, 0.559, "pi/2 - 1.001"]}
plant:
  mass_scale: [1.3, 1.3, 1.3]
noise: {angle_sigma: 0.001, seed: 7}
