# flow_online_reach_w32.yaml with four more stage-2 epochs at its last setting (window 32 after a
# burn-in of up to 268 transitions): in the shipped actuation members' training records the dev ES
# was still falling at the last epochs (the four epochs at window 32: seed 1 22.3, 20.4, 18.7, 19.5
# mm; seed 2 18.5, 17.7, 18.2, 18.5; seed 4 20.5, 19.8, 19.6, 18.7; stage 2 took each from 55-100
# mm at stage 1's end to about 19). Windows 4, 8,
# 16, 32, 32, 32, 32 at two epochs each (14 stage-2 epochs instead of 10, about 3.5 min more). A
# trial, compared seed for seed with flow_online_reach_w32 on the selection splits.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_long
train:
  rollout_windows: [4, 8, 16, 32, 32, 32, 32]
  rollout_burn_in: [0, 120, 284, 268, 268, 268, 268]
