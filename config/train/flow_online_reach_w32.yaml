# flow_online_reach_long.yaml with its last two stage-2 epochs at a window of 32 transitions
# instead of 16 (burn-in up to 268, so the window still ends by 5 s): the shipped ensembles' 5-s
# error is mostly bias of the mean, a drift that builds over the whole horizon, and a longer
# window lets the Energy Score's gradient see twice as much of it (backpropagation truncated to
# the window, as before). Windows 4, 8, 16, 32, 32 at two epochs each. Tried seed for seed and as a
# seed ensemble; the members of the shipped online ensembles since 2026-12-20 (chosen on dev).
base: flow_online_reach_long.yaml
name: flow_online_reach_w32
train:
  rollout_windows: [4, 8, 16, 32, 32]
  rollout_burn_in: [0, 120, 284, 268, 268]
