# Predicted motion of one vehicle over the planning horizon, equally spaced in time.
string id                        # vehicle id
float64 dt                       # time between samples [s]
float64[] t                      # time from the header stamp [s]
float64[] s                      # arc length along the race line [m]
float64[] d                      # lateral offset from the race line, positive left [m]
float64[] x                      # map frame [m]
float64[] y                      # map frame [m]
float64[] v                      # speed [m/s]
