# flow_ema_from_reference_select64.yaml with stage 2 trained on from the stage-1 weight average
# (train.stage_from_average), where the parent trains on from stage 1's last iterate and its first
# stage-2 epochs validate worse than the stage-1 model they follow. Stage 1 is the parent's.
# A trial, written before training (2026-12-24; rule in results/heldout_paper_size/stage_from_average_rule.md).
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_stage_from_average
train:
  stage_from_average: true
