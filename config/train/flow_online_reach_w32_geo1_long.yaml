# flow_online_reach_w32_geo1.yaml (the friction file's members) with four more stage-2 epochs at
# its last setting (window 32 after a burn-in of up to 268 transitions): windows 4, 8, 16, 32, 32,
# 32, 32 at two epochs each (14 stage-2 epochs instead of 10). The friction members' dev ES was
# still moving at their last epochs (seed 9 retrained 2026-12-23: 27.65, 27.52, 26.30, 26.47 mm over
# epochs 67-70) and their stage 2 is 600 steps in all. The same change on actuation
# (flow_online_reach_w32_long.yaml) was not tried on friction. A trial, 2026-12-23.
# The rule, written before any score: the friction trials' rule, seeds 0 and 2 on dev + the third
# split (evaluation seed 0, at the file's sampling) below the shipped members' 18.705 mm together;
# if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16 --weights 3,3,1, as the file)
# replaces the file only if lower than it on both selection splits (evaluation seeds 0-2).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_long
train:
  rollout_windows: [4, 8, 16, 32, 32, 32, 32]
  rollout_burn_in: [0, 120, 284, 268, 268, 268, 268]
# Seed 0: 20.22 mm (dev 25.68 / third split 17.49, D 0.41 / 0.67; its dev selection kept epoch 69 of
# 74, 27.97 mm, and the four extra epochs read 28.8-29.7) against geo1 seed 0's 18.80 (the file's
# member 0, rescored on this host: 18.80): no go. Seed 2 was stopped in training, as for rho 0.9:
# it would need 17.19, below every friction single scored.
