# Ablation "without physics" of flow_long_s8: identical schedule, no structural reference condition.
base: flow_long_s8.yaml
name: flow_long_s8_no_physics
model:
  use_physics: false
