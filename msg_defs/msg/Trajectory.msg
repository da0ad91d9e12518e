# The trajectory a planner selected, with how its candidate pool fared in the feasibility checks.
std_msgs/Header header           # stamp: planning time; frame_id: frame of x, y, yaw
string agent_id                  # which vehicle this trajectory is for
TrajectoryPoint[] points         # samples, equally spaced in time
float64 cost                     # total cost of the selected candidate [-]
float64 strategy_cost            # w_strat * J_strat part of the cost [-]
uint32 n_candidates              # candidates generated [-]
uint32 n_feasible                # candidates that passed every check [-]
uint32 n_removed_curvature       # removed by the curvature limit [-]
uint32 n_removed_bounds          # removed by the track bounds [-]
uint32 n_removed_acceleration    # removed by the combined acceleration limit [-]
bool fallback                    # true if nothing passed and the least-violating candidate was chosen
float64 planning_time_ms         # wall time spent planning this cycle [ms]
