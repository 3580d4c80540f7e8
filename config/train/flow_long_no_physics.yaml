# Ablation "without physics" of flow_long: identical schedule, no structural reference condition.
base: flow_long.yaml
name: flow_long_no_physics
model:
  use_physics: false
