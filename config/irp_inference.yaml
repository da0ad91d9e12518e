# irp_inference node parameters: the one place every default of the game step is written. Nested keys are
# dotted parameter names (ascent.max_iterations); units, descriptions and ranges are in the descriptors
# (hybrid_planner_ros.game.guidance, game.inference, game.irp). The simulator's GameIRP reads the same
# sections, so a graph race and a core episode are guided alike. Every parameter can be changed live with
# `ros2 param set` from the next tick, except the read-only ones (marked).
irp_inference:
  ros__parameters:
    model_file: ""              # read-only. trained game model (.pt); "" = models/game_model.pt of this package
    raceline_only: false        # read-only. publish the race line as IRP (no model needed)
    rate_hz: 20.0               # read-only. IRP rate on the node clock (with sync_state: the tick grid) [Hz]
    frame_id: map               # frame of the IRP poses
    ego_input: state            # read-only. 'state' (VehicleState on ego/state) or 'odom' (Odometry on ego/odom)
    stale_after_s: 0.5          # an ego state older than this (node clock) gives no IRP [s]
    solve_period_s: 0.0         # solve theta* on ticks at multiples of this; ticks between rebuild the IRP with the last theta*; 0 = every tick [s]
    wait_for_opponents_s: 0.0   # lockstep: hold a tick until opponents as new as the ego state arrive (wall, at most); 0 = never [s]
    autostart: true            # read-only. configure (load the model) and activate at start; false = wait for the lifecycle transitions
    sync_state: false           # read-only. lockstep (sim time): compute on every ego state stamped k / rate_hz (t = 0 included), not on a timer
    guidance:                   # opponent selection (hybrid_planner_ros.game.guidance)
      opponent_range_m: 0.0     # opponents farther than this along the track are ignored; 0 = every opponent (as evaluated) [m]
      stale_after_s: 0.5        # opponents older than the ego state by more than this are ignored [s]
    ascent:                     # projected gradient ascent on Phi (hybrid_planner_ros.game.inference)
      max_iterations: 20        # iterations at most (the paper's budget) [-]
      step_size: 0.1            # eta in the normalised theta cube [-]
      tol: 0.001                # stop when a step moves theta less than this; 0 = never early [-]
      normalise_step: true      # step along the unit gradient (scale-free)
      joint: false              # ascend all three seats jointly and apply the ego's
      backend: compiled         # 'compiled' (one numba call), 'numpy' (its reference) or 'torch' (autograd)
      far_gap_m: 200.0          # an empty seat holds a phantom car this far behind [m]
    irp:                        # IRP construction (hybrid_planner_ros.game.irp)
      horizon_m: 250.0          # IRP length ahead of the car [m]
      spacing_m: 2.0            # sample spacing along s [m]
      block_range_m: 60.0       # a car behind within this gap can be blocked [m]
      overtake_range_m: 60.0    # a car ahead within this gap is overtaken [m]
      decay_length_m: 10.0      # L_s, the length unit of p_decay [m]
      clip_margin_m: 1.15       # the IRP stays this far inside the edges (half the car width + 0.2 m) [m]
      side_deadband_m: 0.5      # closer offsets pass on the roomier side [m]
      block_overlap_gap_m: 0.0  # G: no blocking shift while the car behind is within G along s, full at 2 G; 0 = off [m]
      pass_clearance_m: 0.0     # C: a passing shift keeps at least C beside the opponent's offset; 0 = off [m]
      pass_hold_gap_m: 0.0      # H: a pass lasts until the overtaken car is H behind (no block of a car beside); 0 = off, ends at level noses [m]
