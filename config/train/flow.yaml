# The paper-size Flow predictor (about 2.2 M parameters), sized for this project's 2-core CPU
# budget (one scenario, 64 x 6 s executions at 60 Hz, in about 12-15 min).
# Departures from the paper forced by CPU time are marked "CPU:".
name: flow
data:
  history_s: 0.5            # 30 samples at 60 Hz (the paper's 0.5-s history)
physics:
  substeps: 4
  fit: true
  fit_transitions: 4000
  fit_window_steps: 10
  fit_rounds: 2
  armature_kgm2: 1.0e-5     # the simulated hinges' armature (spirob_sim MjcfOptions): a fixed, known
                            # element of the robot model, not a hidden quantity, so carried as nominal
model:
  type: flow
  use_physics: true
  gru_hidden: 192           # one GRU layer: the recurrent pass over L = 30 dominates training cost
  gru_layers: 1
  cond_dim: 256
  cond_hidden: 704
  cond_layers: 3
  head_hidden: 384
  head_layers: 4
  time_embed_dim: 64
sampling:
  steps: 40                 # the paper: 40 Euler steps per transition at inference
  solver: euler
  truncate: false           # true for physical data (the paper's [-1, 1] rejection sampling)
train:
  seed: 0
  batch_size: 256
  lr: 0.001
  weight_decay: 1.0e-5
  grad_clip: 1.0
  min_lr_scale: 0.1
  rollout_lr_scale: 0.1     # stage 2 continues at stage 1's final rate (0.3 jumped it 3x and hurt)
  stage1_epochs: 20         # CPU: fewer epochs than a GPU run would use
  rollout_windows: [4, 8]   # CPU: windows of 4 and 8 transitions (0.13 s). A third of 16 now fits the
                            # 10-min budget (flow_windows16.yaml) but made dev worse on both scenarios
  rollout_epochs: 1
  rollout_steps_per_epoch: 40
  rollout_batch: 32
  rollout_samples: 4        # K rollouts per history in the geometric Energy Score
  rollout_sample_steps: 4   # CPU: 4 Euler steps inside training rollouts (the paper: 40)
  rollout_grad_block: null  # full backpropagation through the recursive histories (the paper)
  geo_weights: {body: 1.0, ee: 0.5, terminal: 0.5, motion: 0.5}
  lambda_geo: null          # calibrated from training-set gradient norms
  geo_grad_ratio: 0.3       # lambda_geo |grad L_geo| = 0.3 |grad L_FM| on training batches
  lambda_per_window: true   # recalibrated at every new window
  calibration_batches: 4
  val_starts: 2             # dev selection = the test protocol on dev: 5-s rollouts from the repeats'
  val_horizon: 300          # mean history per command (starts at L and at the latest start)
  val_samples: 16
  val_sample_steps: 10      # CPU: dev validation with 10 Euler steps (inference: 40)
  val_every: 5              # stage-1 epochs between validations (stage 2: every epoch)
  debug_steps: 3
  log_every: 10
