# flow_online_reach_w32_geo1.yaml (the friction file's members) trained and sampled with the Flow
# source correlated in time (sampling.source_correlation 0.65, an AR(1) process over the transitions,
# each draw still N(0, I)), so the stage-2 rollouts (burn-in and scored window) and the trainer's dev
# selection sample as the node will. Friction is one draw per execution, persistent over the whole
# horizon, while independent draws make every transition's noise fresh: a rollout cannot hold a
# "slow" or "fast" hypothesis but by what its own history shows, and its fastest early curls end in
# the stalls (data/README.md, "What the stalls are"). A correlated source is a persistent hypothesis
# the Energy Score of the rollouts can teach the model to use. Sampling at a correlation without
# training under it did not help friction (-0.3 to 0.65); under training it helped the actuation
# singles (flow_online_reach_w32_rho065.yaml). A trial, beside flow_online_reach_w32_geo1_rho09.yaml.
# The rule, written before any score (2026-12-23): the friction trials' rule, seeds 0 and 2 on dev +
# the third split (evaluation seed 0, each at its own sampling) below the shipped members' 18.705 mm
# together; if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16, weights as the file's)
# replaces the file only if lower than it on both selection splits (evaluation seeds 0-2).
# Amended before the seed-2 scores, after seed 0 (rho 0.65: 19.28 mm; rho 0.9: 20.29 against
# geo1 seed 0 18.80): seed 2 is trained for rho 0.65 only, since rho 0.9 would need seed 2 below
# 17.12 and no friction single has scored below 18.58; rho 0.9 stops at seed 0 (no go).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_rho065
sampling:
  source_correlation: 0.65
# Seed 0: 19.28 mm (dev 22.11 / third split 17.87, D 1.08 / 1.38), seed 2: 18.73 (21.32 / 17.43, D
# 0.98 / 1.66) against geo1's 18.80 / 18.61: the pair 19.01 against 18.705, no go.
