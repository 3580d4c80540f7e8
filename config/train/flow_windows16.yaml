# The paper-size Flow (flow.yaml) with a third stage-2 rollout window of 16 transitions (0.27 s):
# issue 10's "faster rollouts spent on longer windows". flow.yaml stops at 8 because a
# 16-transition epoch cost as much as 18 stage-1 epochs before the compiled rollout made its
# dev validation cheap; this measures what the longer window costs and buys now.
base: flow.yaml
name: flow_windows16
train:
  rollout_windows: [4, 8, 16]
