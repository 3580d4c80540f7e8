# flow_online_reach_w32_geo1_latent.yaml with its last two stage-2 epochs on the whole 5-s horizon
# (a window of 300 transitions from the recorded history, no burn-in; backpropagation truncated to
# blocks of 32 inputs, every position keeping its gradient to all earlier increments). After a
# burn-in without gradient, the Energy Score of a 32-transition window cannot move the spread that
# the per-rollout latent built up before it, and the latent members came out too wide at 5 s (D
# 1.65-2.72); over the whole horizon the latent's matrix A is trained on what it does to the 5-s
# fan. About 8 s a stage-2 step on one thread (torch path, 32 histories x 4 rollouts). A trial,
# 2026-12-23.
# The rule, written before any score: the friction trials' rule, seeds 0 and 2 on dev + the third
# split (evaluation seed 0, at their own sampling, the latent unscaled) below the shipped members'
# 18.705 mm together; if so, seed 6 and the bundle of 0, 2, 6 (spirob-ensemble --bf16 --weights
# 3,3,1) replaces the file only if lower than it on both selection splits (evaluation seeds 0-2).
base: flow_online_reach_w32_geo1_latent.yaml
name: flow_online_reach_w32_geo1_latent_full
train:
  rollout_windows: [4, 8, 16, 32, 300]
  rollout_burn_in: [0, 120, 284, 268, 0]
  rollout_grad_block: 32
# Seed 0: 19.07 mm (dev 20.67 / third split 18.27, D 1.28 / 1.60, S90 88 / 94 %), seed 2: 19.48
# (21.36 / 18.53, D 1.44 / 1.98, S90 96 / 97 %); 34.1-34.2 min a member (the two 300-transition
# epochs 9-11 min each), two side by side: the pair 19.27 against 18.705, no go. The whole-horizon
# epochs narrow the latent's fans (D 2.12 / 2.72 -> 1.60 / 1.98 on the third split) and lower both
# seeds on both splits (20.21 -> 19.07, 22.22 -> 19.48); seed 0's dev ES is 1.03x its floor, the
# lowest dev ES of any friction single, but the third split still reads it too wide.
# A second trial, its rule written before any score of it (2026-12-23, evening): the latent scaled
# at sampling (results/heldout_seeds_flow_online/scale_latent.py: A -> s A), s among 0.25, 0.5,
# 0.75 and 1. The scaled latent trial above chose s on seed 0's dev alone, and dev rewards width;
# here s is chosen by seed 0's ES on dev + the third split together (48 executions, evaluation
# seed 0, the selection score). Seed 0 has then been selected on, so the go needs both: seed 2 at
# that s below geo1 seed 2's 18.612 mm on the same splits (dev 22.53 / third split 16.66), and
# seeds 0 and 2 together below 18.705; if so, seed 6 and the bundle, as above. Seeds 0 and 2 are
# retrained on this host first (the member files were on another machine); s = 1 re-measures their
# records (19.073 and 19.476).
# Its scores (2026-12-23, late; retrained here, 33.8 / 32.7 min two side by side; tables by
# bundle_grid.sh VARY=latent_scale in results/heldout_seeds_flow_online/latent_scale_*): seed 0 at
# s = 0.25 / 0.5 / 0.75 / 1: 18.27 / 17.78 / 17.98 / 18.69 mm, so s = 0.5 (dev 21.09 / third split
# 16.12, D 0.94 / 1.31, S90 75 / 84 %); seed 2 at 0.5: 17.36 (20.18 / 15.95, D 0.97 / 1.42) below
# geo1 seed 2's 18.612, and the pair 17.57 below 18.705: go, seed 6 and the bundle. The retrains do
# not reproduce the earlier host's members (s = 1: 18.69 and 18.83 here against 19.07 and 19.48
# recorded): training is not bit-reproducible across machines. The data and the evaluation are:
# the shipped file's members 0 and 2 re-scored here read 18.80 and 18.61 as recorded
# (checkpoint_shipped_members_rescored_friction_variation.md).
# Seed 6 and the bundle (2026-12-24, an AMD EPYC host with AVX512-BF16, 13.6-14.1 min a member; seeds
# 0 and 2 retrained again: at s = 0.5 17.80 and 17.48 mm, the go held): seed 6 at 0.5 reads 19.87
# (D 0.71 / 0.95). The bundle of the three at s = 0.5 (spirob-ensemble --bf16 --weights 3,3,1)
# against the file, both bf16, on the selection splits, evaluation seeds 0-2: 17.22 against 17.29,
# lower on dev (20.70 / 21.67) and higher on the third split (15.48 / 15.11): not lower on both,
# the file stays (checkpoint_latent_full_x0.5_friction_variation.md). Held-out, reported after:
# 13.99 against 13.69 mm over evaluation seeds 0-5 (1.12x / 1.10x, D 1.47 / 1.23, S90 91.6 / 84.1 %;
# split_latent_full_x0.5_heldout.md).
