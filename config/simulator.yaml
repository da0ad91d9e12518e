# simulator node parameters (the core simulator's own settings are in sim.yaml, scenarios in scenarios.yaml).
simulator:
  ros__parameters:
    scenario: T1                 # 'T1', 'T5' or 'random'
    episode_index: 0             # with 'random': which episode of the seeded set
    track: YasMarina             # vendored track name or centre-line CSV path (its safe race line is computed and cached)
    raceline_csv: ""             # race-line CSV for a CSV track; "" = the computed safe line
    seed: 0                      # episode seed
    duration_s: 0.0              # episode length; 0 = the scenario's own [s]
    ego_id: ego                  # the car planned over the graph (its trajectory on <ego_id>/trajectory)
    frame_id: map                # frame of the published poses
    trajectory_timeout_s: 2.0    # wall time to wait for the ego's trajectory before reusing the last [s]
    max_consecutive_timeouts: 5  # end the episode with an error after this many steps in a row without a trajectory
    wait_between_replans: trajectory  # what answers a state between replanning steps: 'trajectory' (a planner planning every state), 'strategy' (the IRP node's, for a planner with plan_period_s; hybrid-race's), 'none'
    summary_file: ""             # write the episode's metrics as JSON here ("" = do not)
    startup_timeout_s: 60.0      # wall time to wait for the ego planner to appear [s]
    settle_s: 0.2                # wall time between the graph being ready (every publisher matched, the managed nodes' and wait_for_topics' publishers' included) and the first step; without either, about 1.5 [s]
    wait_for_topics: ""          # comma-separated topics that need a publisher before the first step, e.g. "irp,predictions"; their publishers' matches are waited for too
    wait_for_subscriber: ""      # a node (e.g. recorder) that must subscribe to wait_for_subscriber_topics first; "" = none
    wait_for_subscriber_topics: ""  # comma-separated topics that node must subscribe to (those with a publisher once the managed nodes are up); "" = every topic with one
    manage_nodes: ""             # comma-separated lifecycle nodes to configure and activate before the first step (started with autostart false)
    sim_config: ""               # core simulator settings; "" = config/sim.yaml
    collision_mode: evaluation   # 'evaluation' (count) or 'data_generation' (penalise speeds)
    ego_control: trajectory      # 'trajectory' (the simulator tracks the plan) or 'drive' (AckermannDriveStamped on <ego>/drive from tracking_controller)
