# diffusion_v_ema_from_reference.yaml with the physics reference at 1 substep instead of 4: the
# physics-substeps trial's diffusion (flow_ema_from_reference_select64_substeps1.yaml; rule in
# results/heldout_paper_size/physics_substeps_rule.md); the same change for both types.
base: diffusion_v_ema_from_reference.yaml
name: diffusion_v_ema_from_reference_substeps1
physics:
  substeps: 1
