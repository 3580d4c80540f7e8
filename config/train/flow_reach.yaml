# The paper-size Flow (flow.yaml) with stage-2 rollouts that reach the full 5 s, as the shipped
# online Flow's (flow_online_reach.yaml): before each window of H transitions a rollout first
# samples up to train.rollout_burn_in transitions without gradient (drawn uniformly at every
# step; the compiled inference rollout at rollout_sample_steps), so the window starts where the
# model's own rollout got and is scored against the record there. Windows 4, 8, 16 reach 4, 128
# and 300 transitions (0.07, 2.1 and 5 s at 60 Hz); backpropagation is truncated to the window.
# Issue 10: the cheaper transitions spent on longer training rollouts, within 10 min.
base: flow.yaml
name: flow_reach
train:
  rollout_windows: [4, 8, 16]
  rollout_burn_in: [0, 120, 284]
