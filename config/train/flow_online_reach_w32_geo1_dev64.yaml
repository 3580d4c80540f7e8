# flow_online_reach_w32_geo1.yaml (the friction file's members) selected on a larger, fresh dev
# split: trained with --data bags/friction_variation_dev64, whose train/ is bags/friction_variation's
# (generator seed 0) and whose dev/ is 64 executions of generator seed 86028121 (32 a command)
# instead of the 16 of seed 0. Nothing else differs: the dev split only chooses the epoch (the
# trainer validates from a generator of its own), so a seed can only keep or change its epoch.
# Why: dev's 8 repeats a command spread wider than the generator (the true distribution reads D
# 0.78 / 0.59 on dev's curl / curl_chirp; README, "What the true distribution reads"), so the dev
# ES favours fans too wide for every other split; the file's member of seed 6, which kept its
# stage-1 epoch 20 on dev, is the one at D 2.07 held-out. A trial (issue 13, 2026-12-24); the rule,
# written before training, is results/heldout_seeds_flow_online/dev64_rule.md.
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo1_dev64
