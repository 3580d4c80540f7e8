# The online Flow predictor: the paper's method (0.5-s history through a GRU, the fitted
# physics reference as condition, conditional rectified flow, the same two training stages)
# at a size whose 64 x 300 ensemble (5 s at 60 Hz) takes 0.45-0.57 s on one thread of this
# 2-core machine through the compiled rollout (README, "Sampling speed";
# bench/bench_predictor_speed.py --checkpoints <this checkpoint>). Only what differs from
# flow.yaml is here.
base: flow.yaml
name: flow_online
physics:
  substeps: 1               # fitted reference on dev: one-step 0.332 mm (4 substeps: 0.340), 300-step
                            # open loop 74.0 mm (71.7); half the cost of 2 substeps
model:
  gru_hidden: 32            # the GRU re-runs over the L = 30 window every transition: its cost dominates
  cond_hidden: 256
  cond_layers: 2
  head_hidden: 192
  head_layers: 2
sampling:
  steps: 2                  # Euler steps per transition at inference (the paper: 40)
  solver: euler
train:                      # a cheap model (about 2.5 s per stage-1 epoch): more of the paper's schedule
  stage1_epochs: 60
  rollout_windows: [4, 8, 16]
  rollout_epochs: 2
  rollout_steps_per_epoch: 60
  rollout_sample_steps: 2   # stage-2 rollouts and dev selection with the solver the node runs
  val_sample_steps: 2
  val_starts: 4             # a less noisy dev selection (the 2 x 16 of flow.yaml moved by 5-30 mm per epoch)
  val_samples: 32
