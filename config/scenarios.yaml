# Scenario settings (hybrid_planner_ros.sim.scenarios); every key is optional, the values below are the defaults.
scenarios:
  t1:                            # straight-line defence on the longest low-curvature stretch
    ego_speed_mps: 45.0
    opponent_speed_mps: 50.0
    gap_m: 40.0                  # ego ahead of the opponent [m]
    entry_m: 60.0                # opponent's start after the straight's beginning [m]
    opponent_offset_m: 0.0       # opponent's lateral offset d [m] (0: on the race line)
    ego_p_vel: 0.9               # the ego runs at 0.9 v_ref so the opponent closes in
    opponent_p_vel: 1.0
    kappa_straight_max_1pm: 0.004
    duration_s: 20.0
  t5:                            # hairpin defence: the tightest corner after a straight
    ego_before_braking_m: 25.0
    gap_m: 12.0
    ego_speed_ratio: 1.0         # ego speed = ratio * v_ref at its start
    opponent_speed_advantage_mps: 3.0
    inside_offset_m: 2.5         # towards the inside of the corner, capped by the track's room
    ego_p_vel: 1.0
    opponent_p_vel: 1.0
    min_straight_m: 150.0
    kappa_straight_max_1pm: 0.004
    duration_s: 20.0
  random:                        # the randomized evaluation set
    n_episodes: 200
    n_opponents: 2
    speed_ratio_min: 0.6         # start speed = U(min, max) * v_ref(s)
    speed_ratio_max: 1.0
    spacing_min_m: 15.0          # consecutive cars U(min, max) apart along s [m]
    spacing_max_m: 40.0
    max_offset_m: 3.0            # |d| <= this and inside the track by half the car width + edge_margin_m
    edge_margin_m: 0.5
    duration_s: 30.0
    seed: 0
