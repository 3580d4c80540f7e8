# flow_online_reach.yaml with four more stage-2 epochs at its last setting (window 16 after a
# burn-in of up to 284 transitions, reaching 5 s): in flow_online_reach the dev ES was still
# falling at the last epoch (the last epoch was the best in three of four runs), and a
# checkpoint from stage 2 has to beat stage 1's best to be selected. Windows 4, 8, 16, 16, 16 at
# two epochs each (10 stage-2 epochs instead of 6). A trial, compared seed for seed.
base: flow_online_reach.yaml
name: flow_online_reach_long
train:
  rollout_windows: [4, 8, 16, 16, 16]
  rollout_burn_in: [0, 120, 284, 284, 284]
