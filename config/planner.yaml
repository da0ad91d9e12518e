# Frenet sampling planner (hybrid_planner_ros.planning.PlannerConfig). Every key is optional; the values
# below are the defaults (the published baseline's settings where it has one, REFERENCE section 3).
# Units are in the key names; time integrals are sums over the samples t = dt .. T times dt.
planner:
  ros__parameters:
    # -- sampling ---------------------------------------------------------------------------------
    horizon_s: 3.0               # end time T of every polynomial [s]
    n_steps: 30                  # samples per trajectory, at t = dt, 2 dt, ..., T (dt = T / n_steps = 0.1 s)
    n_end_offsets: 15            # lateral end offsets per set: n - 1 spread between the shrunk bounds, plus d = 0
    n_end_speeds: 40             # end speeds: n - 1 from linspace(end_speed_min, v_hi), plus p_vel * v_raceline
    end_speed_min_mps: 1.0       # lowest sampled end speed [m/s]
    end_speed_scale: 1.2         # v_hi = min(end_speed_scale * max(v0, v_raceline), v_max) [-]
    track_relative_set: true     # second set of n_end_offsets x n_end_speeds: lateral motion ending parallel
                                 # to the track centre instead of the race line (1200 candidates in all)
    centre_smoothing_m: 15.0     # std dev of the Gaussian smoothing of the track centre's offset [m]
    min_s_dot_mps: 0.5           # floor of s_dot where it divides (path derivative d' = d_dot / s_dot) [m/s]
    # -- feasibility (soft: if nothing passes, the least-violating candidate is used) --------------
    bound_margin_m: 0.2          # bounds shrunk by half the car width plus this margin [m]
    gg_shape: ellipse            # 'ellipse' (as the race line's speed profile) or 'diamond' (the baseline's)
    gg_margin_mps2: 0.8          # every acceleration limit reduced by this margin [m/s^2]
    speed_tolerance_mps: 0.5     # speeds above v_max + tolerance violate the acceleration check [m/s]
    # -- cost J = w_v c_v + w_k c_k + w_rl c_rl + w_pr sum_i c_pr,i + w_strat J_strat ------------------
    w_velocity: 100.0            # c_v = int ((v - p_vel v_ref(s)) / v_ref(s))^2 dt   [s]  -> weight [1/s]
    w_curvature: 1000.0          # c_k = int (kappa - kappa_ref(s))^2 dt           [s/m^2] -> [m^2/s]
    w_raceline: 0.1              # c_rl = int d^2 dt                               [m^2 s] -> [1/(m^2 s)]
    w_proximity: 5000.0          # c_pr,i = int exp(-a ds_i^2 - b dd_i^2) dt       [s]  -> [1/s]
    proximity_ds_coeff_1pm2: 0.015  # a: longitudinal decay of the proximity Gaussian [1/m^2]
    proximity_dd_coeff_1pm2: 0.5    # b: lateral decay of the proximity Gaussian [1/m^2]
    w_strat: 0.0                 # J_strat = int |d - d_IRP(s)| ds [m^2] -> [1/m^2]; 0 = the baseline planner
    # -- safe braking (node's bad-input path) --------------------------------------------------------
    braking_decel_mps2: 8.0      # constant deceleration of braking_trajectory [m/s^2]
