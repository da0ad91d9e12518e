# sampling_planner node parameters (the planner's own settings are in planner.yaml).
sampling_planner:
  ros__parameters:
    agent_id: ego              # id written into each Trajectory
    frame_id: map              # frame of the published poses
    planner_config: ""         # planner YAML; "" = config/planner.yaml
    vehicle_file: ""           # vehicle YAML; "" = config/vehicle_eav24.yaml
    w_strat: 0.0               # weight of J_strat = int |d - d_IRP| ds [1/m^2]; 0 = baseline planner
    use_strategy_speed: true   # scale the target speed by p_vel from StrategyParams
    p_vel: 1.0                 # target speed scale when no fresh StrategyParams is there [-]
    wait_for_predictions_s: 0.0  # lockstep: hold a state until predictions as new as it arrive (wall, at most) [s]
    wait_for_irp_s: 0.0        # lockstep, w_strat > 0: hold a state until an IRP as new as it arrives (wall, at most) [s]
    irp_timeout_s: 0.5         # IRP / strategy older than this (vs the ego state's stamp) are stale [s]
    prediction_timeout_s: 0.5  # predictions older than this are ignored [s]
    offtrack_tolerance_m: 1.0  # car centre this far beyond an edge counts as off track [m]
    plan_rate_hz: 0.0          # 0 = plan on each new ego state (lockstep); > 0 = fixed rate [Hz]
