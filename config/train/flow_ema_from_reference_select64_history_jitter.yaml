# flow_ema_from_reference_select64.yaml with the flow-matching histories jittered (train.history_jitter_rad 3.5e-5: a random walk
# of 0.035 mrad a step before q_t, the per-joint sd of the comparison's seed-0 Flow and diffusion one-step
# draws at rest, 0.0354 / 0.0360 mrad; results/heldout_paper_size/history_jitter_before.md). Their rollouts
# at rest react to the jitter of their own draws, which no recorded history shows, and release early.
# A trial, written before training (2026-12-25; rule in results/heldout_paper_size/history_jitter_rule.md);
# the same change for both types.
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_history_jitter
train:
  history_jitter_rad: 3.5e-5
