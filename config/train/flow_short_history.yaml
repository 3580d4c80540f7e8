# Ablation "short history": the paper-size Flow with two observations of history.
base: flow.yaml
name: flow_short_history
data:
  history_steps: 2
