# flow_online_reach_w32.yaml (the actuation file's members) with its last two stage-2 epochs at a
# window of 64 transitions (1.07 s) instead of 32, after a burn-in of up to 236 (so the window
# still ends by 5 s): the bad actuation seeds' ensembles snap through 0.1-0.2 s early as a whole,
# a timing error that a 32-transition window (0.53 s) rarely holds both sides of. Windows 4, 8,
# 16, 32, 64 at two epochs each; backpropagation through the whole window, truncated before it
# as before. A trial, compared seed for seed with flow_online_reach_w32.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w64
train:
  rollout_windows: [4, 8, 16, 32, 64]
  rollout_burn_in: [0, 120, 284, 268, 236]
