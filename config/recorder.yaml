# recorder node parameters.
recorder:
  ros__parameters:
    topics: [""]                # topics to record; [""] = every topic on the graph
    output: ""                  # bag folder to create (must not exist); "" = bags/recording_<wall time>
    split_max_mb: 0.0           # new split after this many MB of messages; 0 = no size split [MB]
    split_max_duration_s: 0.0   # new split after this long on the node clock; 0 = no time split [s]
    discovery_period_s: 0.5     # how often the graph is searched for the topics [s]
    flush_period_s: 0.5         # write what was received to disk this often: a SIGKILL loses about this much; 0 = at 1 MiB chunks [s]
