# Parameters of `ros2 run spirob_predictor recorder_node` (see nodes/recorder_node.py).
/**/recorder_node:
  ros__parameters:
    output: ""                 # new bag folder; "" = ./spirob_<date>_<time>
    # topics: [joint_states, tendon_command, tendon_command_applied, tendon_command_plan, tendon_state, markers]
    #                          # unset = every topic in the graph (relative names resolve in the node's namespace)
    exclude: ["/rosout", "/parameter_events"]   # never recorded when recording everything
    best_effort_depth: 1000    # queue of best-effort subscriptions (reliable ones keep all)
    discovery_period_s: 0.2    # how often new topics are looked for
    diagnostics_period_s: 1.0
    drain_s: 10.0              # on Ctrl-C, take what DDS still holds (until its queues are empty), at most this long
