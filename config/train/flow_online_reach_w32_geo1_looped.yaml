# The friction file's recipe (flow_online_reach_w32_geo1.yaml) unchanged, to be trained on
# bags/friction_variation_looped (scenario friction_variation_looped: each execution its profile
# twice in a row, the first 6 s bit for bit the executions of bags/friction_variation). Only the data
# differ: the second run starts at the profile's restart, which the online demo's looped command
# puts the robot through every 6 s. A trial, written before training (2026-12-25; rule in
# results/looped_profile/rule.md).
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_looped
