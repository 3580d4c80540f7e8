# flow_ema_from_reference_select64.yaml with the physics reference integrated in 1 linearly implicit
# substep a sampling interval instead of 4 (the online files' setting). The Flow generates its increment
# from that reference (model.increment_base "reference"); a reference that reacts harder to a drift in
# its history (ramp gain 3.5 against 1.7; results/heldout_paper_size/reference_ramp_gain.md) gives the
# network a correction to learn, as the online member learnt it. A trial, written before training
# (2026-12-25; rule in results/heldout_paper_size/physics_substeps_rule.md); the same change for both types.
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_substeps1
physics:
  substeps: 1
