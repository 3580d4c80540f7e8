# The actuation file's recipe (flow_online_reach_w32_from_reference.yaml) unchanged, to be trained on
# bags/actuation_disturbance_looped (scenario actuation_disturbance_looped: each execution its profile
# twice in a row, the first 6 s bit for bit the executions of bags/actuation_disturbance). A trial,
# written before training (2026-12-25; rule in results/looped_profile/actuation_rule.md).
base: flow_online_reach_w32_from_reference.yaml
name: flow_online_reach_w32_from_reference_looped
