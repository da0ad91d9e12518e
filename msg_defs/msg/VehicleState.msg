# A vehicle's state in the map frame and in the race line's Frenet frame.
std_msgs/Header header           # stamp: time of the state; frame_id: map frame
string id                        # vehicle id, e.g. "ego", "opp1"
geometry_msgs/Pose pose          # position [m] and orientation in the map frame
float64 v                        # speed along the heading [m/s]
float64 a                        # longitudinal acceleration [m/s^2]
float64 yaw_rate                 # [rad/s]
float64 s                        # arc length along the race line [m]
float64 d                        # lateral offset from the race line, positive left [m]
float64 s_dot                    # ds/dt [m/s]
float64 s_ddot                   # d2s/dt2 [m/s^2]
float64 d_dot                    # dd/dt [m/s]
float64 d_ddot                   # d2d/dt2 [m/s^2]
bool frenet_valid                # true: s .. d_ddot are exact (e.g. from the simulator); false: only pose and v count
