# Flow with a longer, cheaper stage-2 schedule (issue 3, section 7, actuation_disturbance): the
# compact flow_online network (the paper's method, about 0.3 M parameters) so that rollout windows
# of 32 transitions (0.53 s, a sixth of the 3-s snap-through) fit the 2-core CPU budget, with
# 2 Euler steps inside training rollouts and dev selection on 4 starts x 32 samples.
# Inference uses the paper's 40 Euler steps. Only what differs from flow_online.yaml is here.
base: flow_online.yaml
name: flow_long
sampling:
  steps: 40                 # the paper: 40 Euler steps per transition at inference
train:
  stage1_epochs: 40         # CPU: flow_online's dev ES flattened after about 40 epochs
  rollout_windows: [8, 16, 32]
  rollout_epochs: 1
  rollout_steps_per_epoch: 60
  val_every: 5
