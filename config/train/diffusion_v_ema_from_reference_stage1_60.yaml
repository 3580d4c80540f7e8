# diffusion_v_ema_from_reference.yaml with flow_ema_from_reference_select64_stage1_60.yaml's changes (a
# 60-epoch stage 1, the data projection limits): the probe's diffusion side
# (results/heldout_paper_size/stage1_probe_rule.md).
base: diffusion_v_ema_from_reference.yaml
name: diffusion_v_ema_from_reference_stage1_60
model:
  projection_limits: data
train:
  stage1_epochs: 60
