# ROS-free multi-agent simulator (hybrid_planner_ros.sim.SimConfig). Every key is optional; the values below
# are the defaults. Units are in the key names. controller_* fill the controller's settings; the
# opponent prediction is config/opponent_prediction.yaml's (prediction_* keys here would override it);
# opponents_prediction_* keys give the simulated opponents a prediction of their own, e.g.
# opponents_prediction_follow_gap_m: 8.0 for opponents that expect a car behind them not to drive through them
# (docs/evaluation.md, "A car ahead that makes room"); the ego keeps the shared one. The cars the simulator
# plans with the published planner (the opponents, every car of data generation, the studies' baseline row)
# predict without the ego's own parts (sim.config.DEFAULT_OPPONENTS_PREDICTION).
simulator:
  dt_s: 0.05                     # integration step [s]
  replan_period_s: 0.1           # each agent replans this often; a multiple of dt_s [s]
  tracking: kinematic            # 'kinematic' (pure pursuit + single-track model) or 'ideal' (placed on the plan)
  collision_mode: evaluation     # 'evaluation' (record, cars keep going) or 'data_generation' (speed penalties)
  start_acceleration: planned    # kinematic: replan from the plan's accelerations ('planned') or the measured ('measured')
  ego_index: 0                   # agent whose collisions, gaps and position change are the episode's metrics
  rear_penalty_1pm: 20.0         # data_generation: rear car's speed *= exp(-20 c) per step of overlap c [1/m]
  front_penalty_1pm: 5.0         # data_generation: front car's speed *= exp(-5 c) per step of overlap c [1/m]
  offtrack_speed_factor: 0.97    # speed *= this per step while a car's centre is clamped at a track edge [-]
  rear_axle_to_centre_m: null    # distance rear axle -> car centre [m]; null: wheelbase / 2
  trajectory_points: 31          # trajectories of unequal length are resampled to this many points
  record_log: false              # keep per-step states in the episode result
  opponents_prediction_brake_hold_s: 0.0  # the opponents do not keep a braking car braking (the ego's prediction does) [s]
  controller_lookahead_time_s: 0.3   # pure pursuit look-ahead L_d = clip(t * v, min, max) [s]
  controller_lookahead_min_m: 4.0    # [m]
  controller_lookahead_max_m: 30.0   # [m]
  controller_speed_gain_1ps: 2.0     # a_cmd = a_plan + k (v_plan - v) [1/s]
  # Planner settings of every car the simulator plans itself (the opponents, every car of data generation,
  # the studies' baseline row), laid over config/sampling_planner.yaml's planner: any planner key with this
  # prefix. They drive the published planner, so the ego's contact check is off for them.
  opponent_planner_collision_horizon_s: 0.0
  opponent_planner_collision_hold_offset_m: 0.0
  opponent_planner_collision_rejoin_time_s: 0.0
  opponent_planner_collision_brake_decel_mps2: 0.0
  opponent_planner_evasive_lateral_s: 0.0
  opponent_planner_collision_heading_footprint: false
  opponent_planner_collision_ego_heading_footprint: false
  opponent_planner_collision_closing_time_s: 0.0
  opponent_planner_collision_latest_contact: false
  opponent_planner_evasive_brake_decel_mps2: 0.0
  opponent_planner_fallback_keep_clear: false
