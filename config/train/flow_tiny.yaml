# Tiny Flow model for tests and smoke runs (seconds on a CPU); not for results.
name: flow_tiny
data:
  history_s: 0.1
physics:
  substeps: 2
  fit_transitions: 80
  fit_window_steps: 4
  fit_rounds: 1
model:
  type: flow
  gru_hidden: 16
  gru_layers: 1
  cond_dim: 16
  cond_hidden: 32
  head_hidden: 32
  head_layers: 2
  time_embed_dim: 8
sampling:
  steps: 4
train:
  seed: 0
  batch_size: 32
  lr: 0.003
  stage1_epochs: 2
  rollout_windows: [2, 3]
  rollout_epochs: 1
  rollout_steps_per_epoch: 3
  rollout_batch: 4
  rollout_samples: 2
  rollout_sample_steps: 2
  calibration_batches: 1
  val_starts: 4
  val_horizon: 5
  val_samples: 2
  val_sample_steps: 2
  debug_steps: 2
