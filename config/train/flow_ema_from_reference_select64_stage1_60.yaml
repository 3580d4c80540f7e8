# flow_ema_from_reference_select64.yaml with a 60-epoch stage 1 (the online configs' length; 20 in the
# paper-size recipe for the CPU budget) and the data projection limits in training. A probe
# (2026-12-25; results/heldout_paper_size/stage1_probe_rule.md): does a longer one-step fit make the Flow
# release the curled robot with the command rather than on its own draws' jitter?
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_stage1_60
model:
  projection_limits: data
train:
  stage1_epochs: 60
