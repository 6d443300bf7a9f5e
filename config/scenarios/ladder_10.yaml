name: ladder_10
description: >-
  Brachiation along 11 bars 1.4 m apart (10 swings): the hybrid plant, the state machine
  planning each swing by direct collocation, the H-infinity controller tracking it; noise-free
  nominal plant.
duration: 30.0
control_period: 0.001
time_mode: lockstep
initial_state: [pi/2, 0.0, 0.0, 0.0, 0.0, 0.0]
setpoints:
  - {t: 0.0, theta: [pi/2, 0.0, 0.0]}      # hang straight down until the first swing
ladder: {swings: 10, spacing: 1.4}
