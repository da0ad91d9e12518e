# The sampled race-line reference of a closed track; the Frenet frame has d = 0 on the race line.
std_msgs/Header header           # frame_id: map frame of x, y
string name                      # track name
float64 length                   # lap length along the race line [m]
float64[] s                      # arc length at each sample [m], starting at 0, strictly increasing
float64[] x                      # race line position [m]
float64[] y                      # race line position [m]
float64[] yaw                    # race line heading [rad]
float64[] kappa                  # race line curvature, positive left [1/m]
float64[] w_left                 # distance from the race line to the left edge, along the normal [m]
float64[] w_right                # distance from the race line to the right edge, along the normal [m]
float64[] v_ref                  # speed profile on the race line [m/s]
