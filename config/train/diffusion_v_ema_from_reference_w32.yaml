# diffusion_v_ema_from_reference.yaml with flow_ema_from_reference_select64_w32.yaml's changes (stage-2
# windows to 16 and 32, the data projection limits): the probe's diffusion side
# (results/heldout_paper_size/w32_probe_rule.md).
base: diffusion_v_ema_from_reference.yaml
name: diffusion_v_ema_from_reference_w32
model:
  projection_limits: data
train:
  rollout_windows: [4, 4, 8, 8, 16, 32]
