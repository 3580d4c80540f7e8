# The friction file's recipe unchanged, trained on bags/friction_variation_own_states: the 64 recorded
# training executions plus 384 where the simulator answers from the file's members' own rollout states
# (DAgger; results/own_states/rule.md, written before the data, training and scores; the data by
# results/own_states/own_states.py). Seeds 0 and 2 first, against the file's members 0 and 2 on the
# calibration split; seed 6 and the 3,3,1 bundle only on a go.
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_own_states
