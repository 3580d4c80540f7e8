# flow_ema_from_reference.yaml with its stage-2 rollouts extended progressively to the full 5 s
# (issue 13: "stage-2 rollout windows are extended progressively to the full 5 s, as in the
# paper"; the paper-size configs trained windows of 4 and 8 transitions from recorded histories
# only). Each stage-2 epoch's rollouts first sample up to b transitions without gradient
# (train.rollout_burn_in, the online files' mechanism) and score the window from wherever the
# model's own rollout got: the window ends at most 4, 64, 124, 184, 248 and 300 transitions after
# the history, so the last epoch's training rollouts reach 5 s. The first stage-2 epoch is
# flow_ema_from_reference's own (no burn-in), so dev selection can still keep it.
# A trial, written before training (2026-12-24, rule in results/heldout_paper_size/reach_rule.md);
# diffusion_v_ema_from_reference_reach.yaml is the same change for diffusion.
base: flow_ema_from_reference.yaml
name: flow_ema_from_reference_reach
train:
  rollout_burn_in: [0, 60, 120, 180, 240, 292]
