# track_server parameters (units in the descriptions).
track_server:
  ros__parameters:
    track: YasMarina         # vendored track name or path of a centre-line CSV (x_m,y_m,w_tr_right_m,w_tr_left_m)
    raceline: safe           # 'safe' (ours, >= 1.45 m from both edges) or 'tum' (vendored only)
    raceline_csv: ""         # path of a race-line CSV (x_m,y_m); "" = vendored, or computed and cached for a CSV track
    vehicle_file: ""         # vehicle YAML; "" = config/vehicle_eav24.yaml
    frame_id: map            # frame of every published pose
    ds_m: 1.0                # sample spacing of the published reference [m]
