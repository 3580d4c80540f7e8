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
