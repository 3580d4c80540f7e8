# Scenario "internal friction variation" (paper, Simulation): tendon friction loss, joint
# Coulomb friction and viscous damping vary across executions and across links (log-uniform
# factors on the nominal values of spirob_description/data/mechanics.yaml, one per link / per cable), fixed within an
# execution. Two command sequences follow a common curling procedure, one with a chirp.
description: friction and damping vary per execution and per link; curl and curl_chirp
profiles: [curl, curl_chirp]
duration_s: 6.0
sample_rate_hz: 60.0
substeps: 16
q0_rad: 0.0
settle_s: 0.25          # the links land on the floor under pretension, straight
friction:
  joint_frictionloss_factor: [0.25, 4.0]
  joint_damping_factor: [0.5, 2.0]
  tendon_frictionloss_factor: [0.25, 4.0]
disturbance: null
