# diffusion_v_ema_from_reference.yaml trained with eq. 12's projection onto the training split's joint range
# (model.projection_limits: data) from the start, so its stage-2 rollouts and dev selection project as
# the comparison's models have sampled since 2026-12-25 (there the limits were given after training,
# checkpoint.with_data_limits). A trial, written before training (2026-12-25; rule in
# results/heldout_paper_size/trained_data_limits_rule.md); the same change for the three model types.
base: diffusion_v_ema_from_reference.yaml
name: diffusion_v_ema_from_reference_trained_data_limits
model:
  projection_limits: data
