# actuation_disturbance with each execution playing its profile twice in a row (loop_profile), as
# command_player's `loop` does: at 6 s the tensions go from (2.5, 2.5) N back to the profile's start,
# (5.0, 0.5) N, at once, and the second run starts from the arm as the first left it, not from the
# settled curl. The disturbance runs on through both. Not in the paper.
description: actuation_disturbance, each execution its profile twice in a row (restart at 6 s)
profiles: [uncurl_recurl]
duration_s: 12.0
sample_rate_hz: 60.0
substeps: 16
q0_rad: 0.0
settle_s: 3.0
loop_profile: true
friction: null
disturbance:
  sigma_n: 0.15
  correlation_time_s: 0.4
