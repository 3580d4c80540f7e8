# flow_online_reach_w32_geo1.yaml (the friction file's members) with its last two stage-2 epochs on
# the whole 5-s horizon, as flow_online_reach_w32_geo1_latent_full.yaml but without the latent: which
# of the two lowered that trial's members (whole-horizon windows 20.21 -> 19.07 and 22.22 -> 19.48 mm
# on the selection splits with the latent). A window of 300 transitions from the recorded history,
# no burn-in, backpropagation truncated to blocks of 32 inputs, every position keeping its gradient
# to all earlier increments. A trial, 2026-12-23.
# The rule, written before any score: the friction trials' rule, seeds 0 and 2 on dev + the third
# split (evaluation seed 0, at their own sampling) below the shipped members' 18.705 mm together;
# if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16 --weights 3,3,1) replaces the file
# only if lower than it on both selection splits (evaluation seeds 0-2).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_full
train:
  rollout_windows: [4, 8, 16, 32, 300]
  rollout_burn_in: [0, 120, 284, 268, 0]
  rollout_grad_block: 32
# Seed 0: 19.08 mm (dev 24.34 / third split 16.46, D 0.44 / 0.74), its dev selection at epoch 69 (a
# 300-transition epoch); seed 2: 18.46 (22.35 / 16.52, D 0.63 / 1.19), its dev selection at epoch 64
# (window 8: neither whole-horizon epoch beat it on dev); 29.8-29.9 min a member, two side by side:
# the pair 18.77 against 18.705, no go. Without the latent the whole-horizon epochs make the fans
# narrower still (the trainer's dev D 0.23-0.27 in them): it was the latent, not the windows, that
# the latent trial's width came from.
