# diffusion_v_ema_from_reference.yaml with the history encoder's GRU 32 wide instead of 192: the
# history-width trial's diffusion (flow_ema_from_reference_select64_gru32.yaml; rule in
# results/heldout_paper_size/history_width_rule.md); the same change for both types.
base: diffusion_v_ema_from_reference.yaml
name: diffusion_v_ema_from_reference_gru32
model:
  gru_hidden: 32
