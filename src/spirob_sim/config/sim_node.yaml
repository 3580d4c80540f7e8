# Parameters of `ros2 run spirob_sim sim_node` (see sim_node.py and spirob_sim/sim_runtime.py,
# SimNodeConfig, where each one is described). Every stamp (joint_states, tendon_state, markers,
# camera/image_raw, /clock, diagnostics) is start_time_s + the simulated time of the measurement
# (+ the start-up wait and any skipped time while following the wall clock: StepPacer.stamp).
/**/sim_node:
  ros__parameters:
    scenario: nominal          # nominal | friction_variation | actuation_disturbance | a scenario YAML path
    seed: 0                    # draws the hidden parameters (friction, disturbance) of this run
    initial_q: []              # 23 joint angles (rad) before settling; [] = the scenario's q0 (straight)
    initial_tensions: []       # 2 tensions (N) to settle under and hold until the first command; [] = pretension
    settle_s: -1.0             # settle time before t = 0 (s); < 0 = the scenario's (>= 3 s with initial_tensions: a curl)
    real_time_factor: 1.0      # simulated s per wall s; 0 = as fast as possible (then publish_clock: true)
    publish_clock: false       # simulated time on /clock, for nodes with use_sim_time
    publish_camera: false      # render camera/image_raw (rgb8 640x480, top-down, MUJOCO_GL=egl)
    camera_rate_hz: 20.0       # one frame every round(60 / rate) steps
    max_catch_up_s: 0.5        # a late tick runs up to this much backlog; beyond, the time is skipped (stamps jump)
    command_timeout_s: 0.5     # a tendon_command older than this (simulated s) is stale ...
    decay_time_s: 1.0          # ... and ramps linearly to the pretension (0.5 N) over this time
    start_time_s: -1.0         # stamp of t = 0 (s since the epoch); < 0 = system time at start
    frame_id: spirob_base
    diagnostics_period_s: 1.0  # wall s
