# Ablation "without physics": the paper-size Flow without the structural reference condition.
base: flow.yaml
name: flow_no_physics
model:
  use_physics: false
