# flow_ema_from_reference_select64.yaml with the history encoder's GRU 32 wide instead of 192 (the
# online files' width): the encoder that reads motion out of the 0.5-s history. The online actuation
# member, trained by its own recipe, holds at rest and damps a small drift (ramp gain 0.60) where
# every paper-size Flow speeds it up (1.54-1.74; results/heldout_paper_size/history_jitter_recipes.md).
# 1.96M parameters against 2.20M. A trial, written before training (2026-12-25; rule in
# results/heldout_paper_size/history_width_rule.md); the same change for both types.
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_gru32
model:
  gru_hidden: 32
