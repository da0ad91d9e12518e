# track_server parameters (units in the descriptions).
track_server:
  ros__parameters:
    track_name: YasMarina    # vendored track; ignored when both CSV paths are set
    raceline: safe           # 'safe' (ours, >= 1.45 m from both edges) or 'tum'
    centerline_csv: ""       # path of a centre-line CSV (x_m,y_m,w_tr_right_m,w_tr_left_m); "" = vendored
    raceline_csv: ""         # path of a race-line CSV (x_m,y_m); "" = vendored
    vehicle_file: ""         # vehicle YAML; "" = config/vehicle_eav24.yaml
    frame_id: map            # frame of every published pose
    ds_m: 1.0                # sample spacing of the published reference [m]
