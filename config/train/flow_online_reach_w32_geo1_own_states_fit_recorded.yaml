# flow_online_reach_w32_geo1_own_states.yaml with the own-state executions in a split of their own, trained on
# but fitting neither the physics reference nor the normalizer (data.extra_train_split;
# results/own_states/rule_fit_recorded.md, written before its training and scores).
base: flow_online_reach_w32_geo1_own_states.yaml
name: flow_online_reach_w32_geo1_own_states_fit_recorded
data:
  extra_train_split: own_states
