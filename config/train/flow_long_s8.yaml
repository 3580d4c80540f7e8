# flow_long with 8 Euler steps inside training rollouts and dev selection (flow_long: 2): tests
# whether narrowing the train/inference solver gap (inference: 40) closes the 40-step deficit.
base: flow_long.yaml
name: flow_long_s8
train:
  rollout_sample_steps: 8
  val_sample_steps: 8
