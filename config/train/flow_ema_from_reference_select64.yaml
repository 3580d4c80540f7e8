# flow_ema_from_reference.yaml selected on dev with the test protocol's own sample count and start
# (issue 13: "selection on dev uses the test protocol"): 64 rollouts from each command's mean
# history at the common start, where the paper-size configs validate 16 from two starts. Over the
# 24 paper-size models trained on 2026-12-24 the 16-sample score rated three of the Flow's six
# actuation models 1.0-7.2 mm better than the protocol reads them on dev (a heavy tail of far
# rollouts that 16 samples miss; results/heldout_paper_size/reach_rule.md). A trial, written
# before training (2026-12-24; rule in results/heldout_paper_size/select64_rule.md).
base: flow_ema_from_reference.yaml
name: flow_ema_from_reference_select64
train:
  val_samples: 64
  val_starts: 1
