# flow_online_reach_w32_geo1.yaml (the friction file's members) with the stage-2 burn-in drawn
# from a source correlated in time (train.rollout_burn_in_source_correlation 0.65; the windows
# and the sampler keep independent draws): such a source drifts whole rollouts, so more windows
# start from states off the record, such as the stalled curls (stalled_samples.py) the
# independent draws reach in a few of 256 samples, and the window's Energy Score teaches the
# model to leave them (noise injected into the states it learns from, not into its targets).
# A trial, compared seed for seed with geo1.
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_burn_in_rho065
train:
  rollout_burn_in_source_correlation: 0.65
