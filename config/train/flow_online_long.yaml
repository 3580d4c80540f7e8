# The online Flow with stage 2 extended to longer rollout windows (issue 13: "stage-2 rollout
# windows extended progressively"): windows of 4, 8, 16, 32 and 64 transitions (0.07-1.07 s at
# 60 Hz) with truncated backpropagation through blocks of 16 transitions
# (train.rollout_grad_block; every prediction keeps its gradient to all earlier increments).
# Everything else is config/train/flow_online.yaml. A trial, not the shipped model:
# results/heldout_seeds_flow_online/table.md compares it on dev and on the held-out split.
base: flow_online.yaml
name: flow_online_long
train:
  rollout_windows: [4, 8, 16, 32, 64]
  rollout_grad_block: 16
