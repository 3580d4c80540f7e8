# friction_variation with each execution playing its profile twice in a row (loop_profile), as
# command_player's `loop` and the online demo do: the second run starts when the tensions of the
# curled arm drop back to the profile's start at once, a restart no 6-s execution of
# friction_variation holds (the demo's es_over_time.png). Not in the paper.
description: friction_variation, each execution its profile twice in a row (restart at 6 s)
profiles: [curl, curl_chirp]
duration_s: 12.0
sample_rate_hz: 60.0
substeps: 16
q0_rad: 0.0
settle_s: 0.25
loop_profile: true
friction:
  joint_frictionloss_factor: [0.25, 4.0]
  joint_damping_factor: [0.5, 2.0]
  tendon_frictionloss_factor: [0.25, 4.0]
disturbance: null
