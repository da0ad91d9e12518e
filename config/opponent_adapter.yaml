# opponent_adapter node parameters: a tracker's output (PoseArray, or one Odometry per car) as the
# `opponents` VehicleStateArray (docs/integration.md, "Opponents from a tracker").
opponent_adapter:
  ros__parameters:
    input: pose_array           # 'pose_array' (PoseArray on tracks) or 'odometry' (one Odometry topic per car)
    frame_id: map               # frame the poses must be in (the track's); others are dropped with one error
    ids: [""]                   # pose_array: car ids by index; [""] = opp1, opp2, ...
    odometry_topics: [""]       # odometry: one Odometry topic per car (id: the name before the last, /perception/opp1/odom -> opp1)
    max_age_s: 0.5              # odometry: cars not heard for this long (stamps) are left out [s]
