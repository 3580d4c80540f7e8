# flow_online_reach_w32.yaml for a training split four times as large (256 executions, e.g.
# bags/friction_variation_train256: `spirob-dataset --scenario friction_variation --out
# bags/friction_variation_train256 --train 256 --dev 16 --test 2 --seed 271828`), with a quarter of
# the stage-1 epochs so that stage 1 takes the same number of gradient steps (about 5,400) and
# stage 2 is unchanged (it counts steps, not epochs): the same compute, four times the friction
# draws. Why: single friction models fail on some held-out executions (samples that never curl, or
# curl the wrong way, D up to 4.8), which looks like too few friction draws in 64 executions.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_more_data
train:
  stage1_epochs: 15
