# State estimate of the H-infinity Kalman filter (brachiation_estimator/estimator_node).
# State order: x = [theta1, theta1_dot, theta2, theta2_dot, theta3, theta3_dot] (N joints, any
# robot: [q0, q0_dot, q1, q1_dot, ...], joint order of `name`).

std_msgs/Header header              # stamp: time of the measurement that was processed

string[] name                       # joint names, e.g. ["joint1", "joint2", "joint3"]
float64[] position                  # estimated joint angles theta_i [rad]
float64[] velocity                  # estimated joint rates theta_i_dot [rad/s]
float64[] covariance                # 2N x 2N a-posteriori P (36 entries: 6x6), row-major, state order above
                                    # [rad^2, rad^2/s, rad^2/s^2 by element]
float64[] innovation                # y - C x_hat_prior for the N (three) angles [rad]

uint8 HEALTH_OK=0                   # measurement used, existence condition held
uint8 HEALTH_NO_MEASUREMENT=1       # measurement missing or invalid: prediction only
uint8 HEALTH_THETA_FALLBACK=2       # existence condition failed: this step used theta = 0
uint8 HEALTH_DIVERGED=3             # estimate non-finite: filter reset to its initial state
uint8 HEALTH_GATED=4                # measurement rejected by the innovation gate: the estimate
                                    # is the last one, held, and suspect (the controller holds
                                    # its last command; docs/reliability.md)
uint8 health                        # one of HEALTH_*
bool healthy                        # true when health == HEALTH_OK
float64 theta                       # configured H-infinity level theta (units of W^-1 * P^-1;
                                    # 0 = Kalman filter); on HEALTH_THETA_FALLBACK this step
                                    # used theta = 0 instead
uint64 step                         # filter steps since start (count)
string message                      # human-readable reason when not healthy
