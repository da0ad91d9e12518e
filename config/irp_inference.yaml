# irp_inference node parameters.
irp_inference:
  ros__parameters:
    model_file: ""              # trained game model (.pt); "" = models/game_model.pt of this package
    raceline_only: false        # publish the race line as IRP (no model needed)
    rate_hz: 20.0               # IRP rate on the node clock [Hz]
    frame_id: map               # frame of the IRP poses
    opponent_range_m: 100.0     # opponents farther than this along the track are ignored [m]
    stale_after_s: 0.5          # opponent and ego data older than this (node clock) are ignored [s]
    sync_state: false           # lockstep: compute a tick once the ego state of that tick has arrived
    max_iterations: 20          # gradient-ascent iterations at most [-]
    joint_ascent: false         # ascend all agents' theta jointly and apply the ego's
