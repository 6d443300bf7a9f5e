name: ladder_irregular
description: >-
  Brachiation along 11 irregular bars (spacing 1.1-1.7 m, ±0.2 m height steps, seeded): the
  hybrid plant, the state machine planning each swing by direct collocation, the H-infinity
  controller tracking it; noise-free nominal plant.
duration: 36.0
control_period: 0.001
time_mode: lockstep
initial_state: [pi/2, 0.0, 0.0, 0.0, 0.0, 0.0]
setpoints:
  - {t: 0.0, theta: [pi/2, 0.0, 0.0]}      # hang straight down until the first swing
ladder: {swings: 10, irregular: true, seed: 0}
