# opponent_prediction node parameters: the one place the prediction's defaults are written. The simulator
# predicts every car with the same `prediction` section (hybrid_planner_ros.prediction.PredictionConfig),
# so a graph race and a core episode plan against the same predictions. Live changes with `ros2 param set`
# take effect from the next opponent message.
opponent_prediction:
  ros__parameters:
    frame_id: map             # frame of the predicted x, y
    autostart: true           # read-only. configure and activate at start; false = wait for the lifecycle transitions
    prediction:
      horizon_s: 3.0          # prediction horizon [s] (the planner's)
      n_steps: 30             # samples over the horizon, at dt .. T [-]
      speed_model: raceline   # 'constant' Frenet speed, or 'raceline': keep the ratio to v_ref(s)
      include_start: false    # prepend the sample at t = 0
      substeps: 4             # RK2 steps per sample of the 'raceline' model [-]
      min_v_ref_mps: 1.0      # floor of v_ref in the speed ratio [m/s]
      lateral_time_constant_s: 1.0  # tau of the lateral model d0 + d_dot0 tau (1 - exp(-t/tau)); 0 = d held [s]
      lateral_bounds: edges   # 'edges': inside the edges at s(t) or no further out than d0, only with a lateral speed; 'track': edge_clearance_m inside the edges at s(t), always
      edge_clearance_m: 0.95  # with lateral_bounds 'track': the predicted centre stays this far inside the edges (half the car width) [m]
      speed_ratio_time_constant_s: 0.0  # 'raceline' model: the ratio to v_ref relaxes to 1 with this time constant; 0 = ratio held [s]
      follow_gap_m: 0.0       # a car predicted to close on a car ahead in its lane keeps this gap along s (no pass-through); 0 = off [m]
      brake_hold_s: 2.0       # a car measured braking is predicted no faster than if it kept that deceleration this long, then held its speed; 0 = off; the ego's own: the simulated opponents and the baseline predict without it (sim.yaml) [s]
      track_hold_offset_m: 0.0  # a car this far off the race line holds its place on the track (the centre line's shift added; less off: that share); 0 = off [m]
