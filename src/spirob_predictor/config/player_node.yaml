# Parameters of `ros2 run spirob_predictor player_node` (see nodes/player_node.py).
/**/player_node:
  ros__parameters:
    bag: ""                    # rosbag2 folder (required), e.g. bags/sim/test/curl_000
    # topics: [/spirob/joint_states, /spirob/tendon_command]   # unset = every topic of the bag
    rate: 1.0                  # speed factor (2.0 = twice as fast)
    loop: false                # start over at the end instead of exiting
    publish_clock: false       # publish the bag's log time on /clock (for use_sim_time consumers)
    wait_for_subscribers: 0    # before starting, wait for this many subscribers on every topic
    start_delay_s: 1.0         # then wait this long before the first message
    qos_depth: 1000            # reliable publisher queue depth
    diagnostics_period_s: 1.0
