# recorder node parameters.
recorder:
  ros__parameters:
    topics: [""]                # topics to record; [""] = every topic on the graph
    output: ""                  # bag folder to create (must not exist); "" = bags/recording_<wall time>
    split_max_mb: 0.0           # new split after this many MB of messages; 0 = no size split [MB]
    split_max_duration_s: 0.0   # new split after this long on stamp_clock; 0 = no time split [s]
    stamp_clock: system         # receive stamps: 'system' (wall clock, as ros2 bag record) or 'node' (sim time with use_sim_time)
    discovery_period_s: 0.5     # how often the graph is searched for the topics [s]
    flush_period_s: 0.5         # write what was received to disk this often: a SIGKILL loses about this much; 0 = at 1 MiB chunks [s]
