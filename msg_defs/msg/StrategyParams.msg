# Strategy parameters theta* found by gradient ascent on the potential Phi, and how the solve went.
std_msgs/Header header
float64 p_vel                    # target speed scale [-], range 0.85..1.1
float64 p_amp                    # overtaking shift amplitude [-], range 0.1..1.2
float64 p_decay                  # spatial decay of a shift [1/m^2], range 0.01..0.5
float64 p_block                  # blocking aggressiveness [s/m], range 0..1
float64 potential                # Phi(x, theta*) [m of progress]
uint32 iterations                # gradient-ascent iterations used [-]
float64 solve_time_ms            # wall time of the ascent plus IRP construction [ms]
bool raceline_only               # true when no model or no opponent in range: IRP is the race line
