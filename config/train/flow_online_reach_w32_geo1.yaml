# flow_online_reach_w32.yaml with the stage-2 rollout Energy Score weighted up: lambda_geo is
# calibrated so that its gradient is as large as the one-step flow-matching loss's
# (geo_grad_ratio 1.0) instead of 0.3 of it. The friction members' failures drift over the whole
# horizon (samples that never curl) while their one-step loss is fine; at equal weight the rollout
# term trains most of that drift away. The friction file's members (seeds 0, 2 and 4, the best
# three of seeds 0-5 on dev and the third selection split: data/README.md).
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_geo1
train:
  geo_grad_ratio: 1.0
