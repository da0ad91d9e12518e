# opponent_prediction node parameters.
opponent_prediction:
  ros__parameters:
    frame_id: map           # frame of the predicted x, y
    horizon_s: 3.0          # prediction horizon [s] (the planner's)
    n_steps: 30             # samples over the horizon, at dt .. T [-]
    speed_model: raceline   # 'constant' Frenet speed, or 'raceline': keep the ratio to v_ref(s)
