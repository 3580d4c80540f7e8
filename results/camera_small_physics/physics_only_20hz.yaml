# config/train/flow.yaml with model.type physics (the physics fit alone), for 20-Hz camera data;
# substeps 12 keeps the 60-Hz configs integration step (50 ms / 12 = 16.7 ms / 4)
name: physics_camera_small
data:
  history_s: 0.5
physics:
  substeps: 12
  fit: true
  fit_transitions: 4000
  fit_window_steps: 10
  fit_rounds: 2
  armature_kgm2: 1.0e-05
model:
  type: physics
sampling:
  steps: 40
  solver: euler
  truncate: false
train:
  seed: 0
  batch_size: 256
  lr: 0.001
  weight_decay: 1.0e-05
  grad_clip: 1.0
  min_lr_scale: 0.1
  rollout_lr_scale: 0.1
  stage1_epochs: 20
  rollout_windows:
  - 4
  - 8
  rollout_epochs: 1
  rollout_steps_per_epoch: 40
  rollout_batch: 32
  rollout_samples: 4
  rollout_sample_steps: 4
  rollout_grad_block: null
  geo_weights:
    body: 1.0
    ee: 0.5
    terminal: 0.5
    motion: 0.5
  lambda_geo: null
  geo_grad_ratio: 0.3
  lambda_per_window: true
  calibration_batches: 4
  val_starts: 2
  val_horizon: 300
  val_samples: 16
  val_sample_steps: 10
  val_every: 5
  debug_steps: 3
  log_every: 10
