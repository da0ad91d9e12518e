# tracking_controller node parameters: the simulator's tracking law (pure pursuit + speed feed-forward,
# hybrid_planner_ros.sim.controller) as a node, from the planner's Trajectory and the car's Odometry to
# ackermann_msgs/AckermannDriveStamped (docs/integration.md, "Driving a car: the tracking controller").
# The law's gains are the simulator's (config/sim.yaml controller_*, dt_s): one source for both.
tracking_controller:
  ros__parameters:
    agent_id: ego               # the car: subscribes <agent_id>/odom and <agent_id>/trajectory, publishes <agent_id>/drive
    frame_id: map               # frame the odometry and the trajectory must be in (the track's)
    wait_for_trajectory_s: 0.5  # lockstep: hold a state until the trajectory planned from it arrives (wall, at most); 0 = follow the newest at once [s]
    sim_config: ""              # where the law's settings are read; "" = config/sim.yaml
