# A2RL EAV24-like car (Super Formula SF23 chassis), limits used for planning and simulation.
# Figures after REFERENCE section 4; a reasonable set, not a manufacturer's data sheet.
vehicle:
  name: EAV24-like
  length_m: 5.2              # overall length
  width_m: 1.9               # overall width
  wheelbase_m: 3.1
  mass_kg: 780.0             # with driver-less stack and fuel/battery
  v_max_mps: 80.0            # top speed cap
  ax_max_mps2: 12.0          # traction-limited forward acceleration
  ax_min_mps2: -18.0         # braking limit (negative)
  ay_max_mps2: 18.0          # lateral (cornering) limit
  power_w: 400000.0          # drive power; drive force limited to power / speed
  drag_coeff_kgpm: 0.44      # aerodynamic drag force = drag_coeff * v^2
  max_curvature_1pm: 0.1     # path curvature limit (planner check)
  max_steer_rad: 0.35        # steering angle limit (simulator)
  max_steer_rate_radps: 1.0  # steering rate limit (simulator)
