# Status of one tick of the nonlinear H-infinity controller (brachiation_control/controller_node).
# Published every tick on `controller_status`, beside the effort command.

std_msgs/Header header              # stamp: stamp of the state estimate this tick used (0 before
                                    # any), i.e. the time base of the measurements (simulated in
                                    # a simulation); not the wall time of the tick

# --- state of the loop ---
uint8 MODE_IDLE=0                   # no state estimate (or no setpoint) yet: zero torque
uint8 MODE_ACTIVE=1                 # feedback control running
uint8 MODE_FAULT=2                  # no valid gain available: zero torque commanded
uint8 MODE_HOLD=3                   # estimate stale (> estimate_timeout): last command held
uint8 MODE_FALLBACK=4               # estimate stale (> hold_timeout): setpoint's equilibrium
                                    # torque only (docs/reliability.md)
uint8 MODE_DEGRADED=5               # the loop is late (tick period or estimate age >
                                    # late_bound): PD + gravity, the conservative law
uint8 mode                          # one of MODE_*
string controller_type              # "hinf" | "lqr" | "pd"
uint64 tick                         # ticks since start (count)
uint32 rejected_inputs              # estimates and setpoints rejected since start (count; the
                                    # reasons are logged, rate-limited)

# --- Riccati solve of this tick ---
bool riccati_ok                     # true: this tick's solve succeeded and verified
bool gain_reused                    # true: this tick used the last good gain (solve failed)
uint32 riccati_failures             # failed solves since start (count)
float64 riccati_residual            # relative residual of A^T P + P A + Q - P S P = 0:
                                    # ||Ric(P)||_F / (2||A^T P||_F + ||Q||_F + ||P S P||_F)
                                    # (dimensionless; NaN when not computed this tick)
float64 solve_time_us               # wall time of linearize + Riccati + verification + gain
                                    # (microseconds)
uint32 solver_iterations            # Newton-Kleinman iterations tried this tick (0: Schur only;
                                    # after a failed Newton-Kleinman, the Schur fallback keeps
                                    # the count of the iterations that were tried)
float64 p_min_eigenvalue            # smallest eigenvalue of P (same unit as P; > 0 required)
float64 rho                         # attenuation level used this tick (dimensionless)

# --- gain and Lyapunov function ---
float64[] gain                      # K = (1/r) B^T P, row-major (N*m per state unit)
uint32 gain_rows                    # rows of K (number of inputs, 2)
uint32 gain_cols                    # columns of K (number of states, 6)
float64 lyapunov_value              # V = 1/2 e^T P e with e = x_hat - x_d

# --- command ---
float64[] tracking_error            # e = x_hat - x_d, [rad, rad/s, rad, rad/s, rad, rad/s]
float64[] effort_unclipped          # u before limits [N*m]
float64[] effort                    # u sent (after limits) [N*m]
bool[] saturated                    # per input: true where the limit clipped u

string message                      # human-readable summary, empty when all is well
