# flow_online_reach_w32.yaml with the stage-2 rollout Energy Score between the two weights tried:
# lambda_geo calibrated so that its gradient is 0.5 of the one-step flow-matching loss's (w32:
# 0.3; flow_online_reach_w32_geo1: 1.0). On actuation_disturbance 1.0 narrowed the fans (held-out
# D 0.41-0.50) and lost on both selection splits; a trial of whether a middle weight keeps the
# spread and still trains the drift away. Not shipped unless dev and the third split say so.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_geo05
train:
  geo_grad_ratio: 0.5
