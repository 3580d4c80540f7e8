# A cheaper online Flow (issues 10 and 11: the node's ensemble is bound by matmul work, about
# 40 MFLOP a transition at K = 64): one hidden layer in the condition MLP instead of two and a
# 128-wide head instead of 192, about 24 MFLOP a transition (the windowed GRU, 12 MFLOP, stays).
# Weights averaged as in flow_online_ema.yaml. A trial: results/heldout_seeds_flow_online/table.md
# compares it with flow_online on the held-out split.
base: flow_online_ema.yaml
name: flow_online_lite
model:
  cond_layers: 1
  head_hidden: 128
