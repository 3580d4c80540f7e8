# flow_online_reach_w32_geo1.yaml (the friction file's members) with its last two stage-2 epochs
# at a window of 64 transitions (1.07 s) instead of 32, after a burn-in of up to 236 (so the
# window still ends by 5 s): the friction members' worst samples stop curling 1-3 s into the
# horizon while the tension still rises (stalled_samples.py), a drift no 32-transition window
# (0.53 s) sees whole. Windows 4, 8, 16, 32, 64 at two epochs each; backpropagation through the
# whole window, truncated before it as before. A trial, compared seed for seed with geo1.
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w64_geo1
train:
  rollout_windows: [4, 8, 16, 32, 64]
  rollout_burn_in: [0, 120, 284, 268, 236]
