# flow_online_reach_w32.yaml with 20 stage-1 epochs instead of 60 (a trial). Why: in the training
# logs of its seeds the dev ES of 5-s rollouts is best around stage-1 epoch 20-25 and then grows
# while the one-step loss still falls (actuation seed 3: 28.0 mm at epoch 20, 80.7 at 60; friction
# seed 5: 41.3 at 10, 82.5 at 60), and stage 2 then spends its ten epochs getting back: for
# actuation seeds 0 and 3 it never did, and the dev selection kept a stage-1 epoch. Stopping stage
# 1 where its rollouts are still good leaves stage 2 the same ten epochs to improve on them.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_short_stage1
train:
  stage1_epochs: 20
