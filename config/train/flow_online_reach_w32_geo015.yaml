# flow_online_reach_w32.yaml with the stage-2 rollout Energy Score weighted down: lambda_geo
# calibrated so that its gradient is 0.15 of the one-step flow-matching loss's (w32: 0.3). On
# actuation_disturbance the heavier weights (0.5, 1.0) narrowed the fans further (the members are
# under-dispersed already, D about 0.5) and lost on both selection splits; a trial of the other
# direction. Not shipped unless dev and the third split say so.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_geo015
train:
  geo_grad_ratio: 0.15
