# The shipped online Flow (flow_online_ema.yaml) with stage-2 rollouts that reach the full 5 s
# (issue 13: "stage-2 rollout windows are extended progressively to the full 5 s"): before its
# window of H transitions, each rollout first samples up to train.rollout_burn_in transitions
# without gradient (a number drawn uniformly at every step; the inference sampler, Euler 2), so
# the window starts from the state the model's own rollout reached and is scored against the
# record there. Windows 4, 8, 16 as before, reaching 4, 128 and 300 transitions (0.07, 2.1 and
# 5 s at 60 Hz); backpropagation is truncated to the window. The same epochs and steps as
# flow_online_ema: the burn-in costs inference only. A trial: results/heldout_seeds_flow_online/
# table.md compares it seed for seed with flow_online_ema.
base: flow_online_ema.yaml
name: flow_online_reach
train:
  rollout_burn_in: [0, 120, 284]
