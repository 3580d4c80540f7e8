# flow_online_reach_w32_geo1.yaml with the stage-2 rollout Energy Score weighted up once more:
# lambda_geo calibrated so that its gradient is twice the one-step flow-matching loss's
# (geo_grad_ratio 2.0). Why: from 0.3 to 1.0 the friction singles' held-out 5-s ES fell from 26.9
# +/- 8.0 to 20.9 +/- 6.6 mm (table.md), and the friction file's remaining failure is of the kind
# the rollout term trains: 9-12 % of a member's samples on the third selection split's curl stall
# at 3-6 rad of total bend under a rising tension (the record: all at 9.4 rad or more by 3 s, in
# training too) and stay or uncurl. A trial, seeds 0 and 2 (the friction file's) first.
base: flow_online_reach_w32_geo1.yaml
name: flow_online_reach_w32_geo2
train:
  geo_grad_ratio: 2.0
