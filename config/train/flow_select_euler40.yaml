# The paper-size Flow (flow.yaml) selected on dev with the test protocol's sampler, 40 Euler steps
# (issue 13: "selection on dev uses the test protocol"), instead of flow.yaml's 10. Why: the
# checkpoint flow_ema.yaml selected for seed 2 on actuation_disturbance scored 31-40 mm on dev at
# 10 Euler steps over three evaluation seeds and 58.0 mm at 40 (its test ES: 61.9), while
# seed 0's scored 30 and 25.6 (test 26.4): at 10 steps dev ranks epochs by a sampler the test
# does not use. Training is flow.yaml's, step for step (validation draws its own noise), so only
# the epoch kept can differ.
base: flow.yaml
name: flow_select_euler40
train:
  val_sample_steps: 40
# Result (actuation_disturbance, seeds 0-2: 24.53 / 43.41 / 61.21 mm): seeds 0 and 1 keep
# flow.yaml's epochs, so flow.yaml's seed spread is not its 10-step selection (results/README.md).
