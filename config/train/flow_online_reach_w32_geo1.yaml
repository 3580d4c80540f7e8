# flow_online_reach_w32.yaml with the stage-2 rollout Energy Score weighted up: lambda_geo is
# calibrated so that its gradient is as large as the one-step flow-matching loss's
# (geo_grad_ratio 1.0) instead of 0.3 of it. The friction members' failures drift over the whole
# horizon (samples that never curl) while their one-step loss is fine; at equal weight the rollout
# term trains most of that drift away. The friction file's members (seeds 0, 2 and 4, the best
# three of seeds 0-5 on dev and the third selection split: data/README.md).
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_geo1
train:
  geo_grad_ratio: 1.0
# A stall-free bundle (a trial, 2026-12-23; the rule written before seeds 9 and 10 are retrained):
# the friction file's error left is its stalled samples (data/README.md, "What the stalls are"),
# which members 2 and 6 draw and seeds 0, 9 and 10 do not (stalled_samples.py, 0-1 of 256 on both
# selection splits' curl); those three are biased and narrow alone (D 0.6-0.9), a mixture of them
# may not be. Seed 0 is the file's member 0 (spirob-ensemble --member 0), seeds 9 and 10 retrained
# here by run.sh's command (each must reproduce its record's epoch, dev ES within 0.1 mm; this host
# is an Intel Xeon, the records an AMD EPYC). The bundle, equal weights, `spirob-ensemble --bf16`
# (source correlation 0, the file's sampling), replaces the friction file only if it is lower than
# the file on both selection splits (dev + third split, evaluation seeds 0-2, K = 64, Euler 2;
# bundle_grid.sh VARY=checkpoint), the rule of every friction bundle; the held-out splits are
# read only after that decision.
# Amended before any score: retrained here, seeds 9 and 10 chose their records' epochs (69, 66) but
# read dev ES 26.30 / 27.70 mm against 26.69 / 28.03 (0.3-0.4 mm apart: torch rounds differently on
# this CPU), so, as for the actuation members, the rule is applied to the recipe's members as
# retrained here, and their stall counts (the trial's premise) are checked and reported first.
# Stalls (third split / dev curl, of 256): member 0 0 / 2, seed 9 1 / 0, seed 10 0 / 0. The bundle:
# 18.19 mm (dev 22.21 / third split 16.17) against the file's 17.37 (21.65 / 15.24): the file stays
# (results/heldout_seeds_flow_online/checkpoint_stall_free_friction_variation.md).
