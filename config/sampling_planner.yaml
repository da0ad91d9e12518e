# sampling_planner node parameters: the one place every planner default is written. The node declares each
# key below as a parameter (nested keys as dotted names, e.g. planner.w_strat) with its unit, description
# and range (hybrid_planner_ros.planning.config, planning.schedule, nodes.sampling_planner); hybrid-race,
# hybrid-eval, hybrid-train and the simulator's opponents read the same file. Every parameter can be
# changed live with `ros2 param set` from the next planning cycle, except the read-only ones (marked).
# The defaults are the best configuration of the evaluation (docs/evaluation.md): the hybrid planner with
# the situation-aware schedule at w_strat = 10 for blocks only, and the ego's contact check over 1.5 s. The
# simulator's own cars (opponents, data generation, the studies' baseline) drive this planner with
# config/sim.yaml's opponent_planner_* keys laid over it: the published planner, without the contact check.
sampling_planner:
  ros__parameters:
    mode: hybrid               # 'hybrid' (J_strat with the IRP, p_vel from StrategyParams) or 'baseline' (w_strat = 0, own p_vel)
    agent_id: ego              # id written into each Trajectory
    frame_id: map              # frame of the published poses
    ego_input: state           # read-only. 'state' (VehicleState on ego/state) or 'odom' (Odometry on ego/odom): one source, one plan per state
    vehicle_file: ""           # read-only. vehicle YAML; "" = config/vehicle_eav24.yaml
    use_strategy_speed: true   # scale the target speed by p_vel from StrategyParams
    p_vel: 1.0                 # target speed scale when no fresh StrategyParams is there [-]
    wait_for_predictions_s: 0.0  # lockstep: hold a state until predictions as new as it arrive (wall, at most) [s]
    wait_for_irp_s: 0.0        # lockstep, hybrid: hold a state until an IRP (and opponents, with the schedule) as new as it arrives [s]
    irp_timeout_s: 0.5         # IRP / strategy / opponents older than this (vs the ego state's stamp) are stale [s]
    prediction_timeout_s: 0.5  # predictions older than this are ignored [s]
    offtrack_tolerance_m: 1.0  # car centre this far beyond an edge counts as off track [m]
    plan_rate_hz: 0.0          # read-only. 0 = plan on each new ego state (lockstep); > 0 = fixed rate [Hz]
    plan_period_s: 0.0         # read-only. lockstep: plan only the states stamped at multiples of this (hybrid-race: the simulator's replan_period_s); 0 = every state [s]
    autostart: true            # read-only. configure and activate at start; false = wait for the lifecycle transitions (docs/integration.md)
    # Frenet sampling planner (hybrid_planner_ros.planning.PlannerConfig): the published baseline's settings
    # where it has one (REFERENCE section 3). Time integrals are sums over t = dt .. T times dt.
    planner:
      # -- sampling -------------------------------------------------------------------------------
      horizon_s: 3.0               # end time T of every polynomial [s]
      n_steps: 30                  # samples per trajectory, at t = dt, 2 dt, ..., T (dt = T / n_steps = 0.1 s)
      n_end_offsets: 15            # lateral end offsets per set: n - 1 spread between the shrunk bounds, plus d = 0
      n_end_speeds: 40             # end speeds: n - 1 from linspace(end_speed_min, v_hi), plus p_vel * v_raceline
      end_speed_min_mps: 1.0       # lowest sampled end speed [m/s]
      end_speed_scale: 1.2         # v_hi = min(end_speed_scale * max(v0, v_raceline), v_max) [-]
      track_relative_set: true     # second set: lateral motion ending parallel to the track centre (1200 candidates in all)
      centre_smoothing_m: 15.0     # std dev of the Gaussian smoothing of the track centre's offset [m]
      min_s_dot_mps: 0.5           # floor of s_dot where it divides (path derivative d' = d_dot / s_dot) [m/s]
      evaluation: fused            # 'fused' (kinematics, checks, cost in one compiled pass) or 'numpy' (the reference; same results)
      # -- feasibility (soft: if nothing passes, the least-violating candidate is used) -------------
      bound_margin_m: 0.2          # bounds shrunk by half the car width plus this margin [m]
      gg_shape: ellipse            # 'ellipse' (as the race line's speed profile) or 'diamond' (the baseline's)
      gg_margin_mps2: 0.8          # every acceleration limit reduced by this margin [m/s^2]
      speed_tolerance_mps: 0.5     # speeds above v_max + tolerance violate the acceleration check [m/s]
      fallback_bounds_relief_m: 0.5  # no feasible candidate: the cheapest within curvature and gg whose bounds violation is within this of the least [m]
      collision_horizon_s: 1.5     # choose among feasible candidates clear of every predicted opponent over this first part of the horizon, if any; 0 = off [s]
      collision_hold_offset_m: 2.0 # with collision_horizon_s: keep clear too of each opponent holding its place on the track where it is this far off the race line (a share below); 0 = off [m]
      collision_rejoin_time_s: 0.0 # with collision_horizon_s: keep clear too of each opponent turning back to the race line, its offset falling with this time constant; 0 = off [s]
      collision_rejoin_speed_ratio: 0.0 # with collision_rejoin_time_s: only opponents slower than this share of v_ref(s) turn back; 0 = every one [-]
      collision_brake_decel_mps2: 0.0 # with collision_horizon_s: keep clear too of each opponent braking this much harder than predicted (never backwards); 0 = off [m/s^2]
      collision_prediction_fallback: false # with the hold, rejoin or brake hypotheses: none clear of all of them -> among those clear of the prediction alone; false: among all feasible
      collision_ego_heading_footprint: false  # with collision_horizon_s: the ego's own rectangle turned by each candidate's heading (across the line); false: aligned
      collision_heading_footprint: true  # with collision_horizon_s: each opponent's rectangle turned by its heading relative to the race line (predicted s, d); false: aligned with the line
      collision_latest_contact: true  # with collision_horizon_s: with no candidate clear, the ones whose first predicted contact is latest (the ninth study); false: any feasible one
      collision_closing_time_s: 0.0  # with collision_horizon_s: a car moving across towards a candidate reaches this times its lateral speed further; 0 = off [s]
      collision_margin_m: 0.3      # clear: centres a car length along s or a car width across apart, plus this [m]
      evasive_lateral_s: 1.2       # with collision_horizon_s: none clear -> also try lateral moves ending after this time (then held); 0 = off [s]
      evasive_brake_decel_mps2: 17.0 # with collision_horizon_s: none clear in the evasive pool either -> also try braking at once at 0.4 .. 1.0 of this, to each lower end speed (then held; the tenth study); 0 = off [m/s^2]
      fallback_keep_clear: true    # with collision_horizon_s: nothing feasible and the fallback's choice meets a predicted car -> the fallback rule over those that keep clear (none: latest first contact), the braking pool included (the eleventh study); false = the fallback ignores the other cars
      # -- cost J = w_v c_v + w_k c_k + w_rl c_rl + w_pr sum_i c_pr,i + w J_strat ----------------------
      w_velocity: 100.0            # c_v = int ((v - p_vel v_ref(s)) / v_ref(s))^2 dt   [s]  -> weight [1/s]
      w_curvature: 1000.0          # c_k = int (kappa - kappa_ref(s))^2 dt           [s/m^2] -> [m^2/s]
      w_raceline: 0.1              # c_rl = int d^2 dt                               [m^2 s] -> [1/(m^2 s)]
      w_proximity: 5000.0          # c_pr,i = int exp(-a ds_i^2 - b dd_i^2) dt       [s]  -> [1/s]
      proximity_ds_coeff_1pm2: 0.015  # a: longitudinal decay of the proximity Gaussian [1/m^2]
      proximity_dd_coeff_1pm2: 0.5    # b: lateral decay of the proximity Gaussian [1/m^2]
      w_strat: 10.0                # J_strat = int |d - d_IRP(s)| ds [m^2] -> [1/m^2]; with the schedule its peak (w = w_strat f)
      # -- safe braking (node's bad-input path) ---------------------------------------------------
      braking_decel_mps2: 8.0      # constant deceleration of braking_trajectory [m/s^2]
    # Situation-aware weight (hybrid_planner_ros.planning.schedule): w = w_strat * f, f in [0, 1] from the gaps.
    schedule:
      enabled: true                # false: the fixed weight w_strat
      behind_range_m: 40.0         # R_behind [m]
      ahead_range_m: 0.0           # R_ahead [m]; 0 = a car ahead never counts: the term is the blocks' (docs/evaluation.md, "The chicane contacts")
      closing_ref_mps: 5.0         # c_ref [m/s]
      closing_offset_mps: 1.0      # c_0 [m/s]
      alongside_gap_m: 0.0         # A: f = 0 while a car is within this gap along s (beside the ego); 0 = off [m]
      clear_gap_m: 0.0             # F: f back in full once every car is this far along s (<= A: a step at A) [m]
      behind_min_p_vel: 0.0        # P: p_vel >= P while a car behind counts (no brake test); 0 = off [-]
      pass_hold_gap_m: 0.0         # H: a car less than this behind is still being passed (counts as ahead, f_i = 1); 0 = off [m]
