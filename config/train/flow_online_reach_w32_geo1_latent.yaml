# flow_online_reach_w32_geo1.yaml (the friction file's members) with a per-rollout latent
# (model.rollout_latent_dim 4): one draw w ~ N(0, I_4) per rollout, A w added to the condition of
# every transition of that rollout. The friction scenario's unknown is one coefficient per
# execution, which moves a whole trajectory one way; independent per-transition sources average it
# out (the stall-free members are narrow and biased: data/README.md, "What the stalls are"), and
# the shipped members get their width from stalls instead. w is one draw that lasts the rollout;
# the one-step loss sees w = 0, so only the stage-2 rollout Energy Score teaches A (the burn-in and
# its window share each rollout's w). Not in the paper; runs on the torch path (the compiled
# rollout refuses a latent model). A trial, 2026-12-23.
# The rule, written before any score: the friction trials' rule, seeds 0 and 2 on dev + the third
# split (evaluation seed 0, at their own sampling) below the shipped members' 18.705 mm together;
# if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16 --weights 3,3,1) replaces the file
# only if lower than it on both selection splits (evaluation seeds 0-2).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_latent
model:
  rollout_latent_dim: 4
# Seed 0: 20.21 mm (dev 21.79 / third split 19.41, D 1.65 / 2.12, S90 96 / 97 %), seed 2: 22.22
# (23.57 / 21.54, D 1.83 / 2.72, S90 98 / 99 %); 15.5-15.8 min a member (torch-path burn-in), two
# side by side: the pair 21.21 against 18.705, no go. The latent turns the geo1 members' narrow fans
# (D 0.45-1.24 at seeds 0 and 2) into too-wide ones: its 5-s effect is trained only through the
# 32-transition windows after a burn-in without gradient.
# A second trial, its rule written before any score of it: the latent scaled down at sampling
# (w's scale s, baked into a copy of the checkpoint by results/heldout_seeds_flow_online/
# scale_latent.py: A -> s A). s is chosen among 0, 0.25, 0.5 and 0.75 by seed 0's dev ES alone
# (16 executions, evaluation seed 0); then the friction trials' rule at that s, seeds 0 and 2 on dev
# + the third split below 18.705 mm together, and if so, as above, seed 6 and the bundle.
# Scaled: seed 0's dev ES at s = 0 / 0.25 / 0.5 / 0.75 / 1: 24.67 / 22.13 / 21.78 / 21.77 / 21.79
# mm, so s = 0.75: seed 0 19.54 (dev 21.76 / third split 18.42, D 1.42 / 1.73), seed 2 19.76 (21.35
# / 18.96, D 1.57 / 2.36), the pair 19.65 against 18.705, no go. Without the latent (s = 0) the same
# model is narrow (D 0.61): the width is the latent's, and it is too much on the third split.
