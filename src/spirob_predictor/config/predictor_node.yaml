# Parameters of `ros2 run spirob_predictor predictor_node` (see runtime/nodes/predictor_node.py
# and runtime/online.py, OnlineConfig; `ros2 param describe` lists ranges and when each applies).
# Sampling speed and ES per solver setting: README.md, "Sampling speed".
/**/predictor_node:
  ros__parameters:
    checkpoint: ""             # checkpoint file or shipped name (flow_online_actuation_disturbance; flow_online_<scenario>_looped for looped commands); "" = flow_online_friction_variation
    K: 64                      # sampled trajectories per ensemble
    horizon_s: 5.0             # prediction horizon (s): round(horizon_s / dt) steps of the checkpoint
    steps: 0                   # ODE steps per transition; 0 = the checkpoint's sampling config (shipped: 2)
    solver: ""                 # euler | midpoint; "" = the checkpoint's (shipped: euler)
    precision: ""              # bf16 | fp32: the compiled rollout's hidden-layer matmuls; "" = the checkpoint's (shipped: bf16, fp32 on CPUs without AVX512-BF16)
    source_correlation: -1.0   # Flow rollouts' source draws correlated in time (AR(1)); 0 = independent (the paper); -1 = the checkpoint's (shipped: friction 0, actuation 0.3)
    source_scale: 0.0          # every source draw multiplied by this (1 = the trained source, the paper); 0 = the checkpoint's (shipped: 1)
    period: 0.25               # a new ensemble every period s (steady clock); slower if sampling takes longer
    seed: 0                    # sampling noise seed
    threads: 1                 # torch intra-op threads (1 is fastest on a busy 2-core machine)
    max_gap_s: 0.0             # a longer pause between joint states resets the history; 0 = automatic
    rate_tolerance: 0.05       # input whose rate differs more than this (relative) is resampled
    marker_times_s: [1.0, 2.5, 5.0]   # horizon times of the mean bodies and tip regions in RViz
    marker_paths: 16           # sampled tip paths drawn in RViz
    frame_id: spirob_base
    diagnostics_period_s: 1.0
    autostart: true            # configure + activate at start (ros2 run); the launch files set false and drive the lifecycle
