# bag_player node parameters.
bag_player:
  ros__parameters:
    bag: ""                    # bag folder to play (required)
    rate: 1.0                  # playback speed factor [-]
    loop: false                # start over at the end
    include_topics: [""]       # only these topics; [""] = all
    exclude_topics: [""]       # never these topics
    start_offset_s: 0.0        # skip this much bag time from the start [s]
    publish_clock: true        # publish /clock from the bag time (unless the bag has its own /clock)
    publish_tf: true           # a bag without /tf: publish map -> <id>/base_link from its vehicle states
    start_delay_s: 0.0         # wait up to this long (wall) before the first message; ends once every played topic has a subscriber [s]
    linger_s: 1.0              # wall time to stay up after the last message (latched topics reach late subscribers) [s]
