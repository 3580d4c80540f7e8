scenario:
  name: actuation_disturbance
  profiles:
  - uncurl_recurl
  duration_s: 2.0
  sample_rate_hz: 60.0
  substeps: 16
  q0_rad: 0.0
  settle_s: 3.0
  friction: null
  disturbance:
    sigma_n: 0.15
    correlation_time_s: 0.4
  description: nominal mechanics, curled start, unrecorded correlated tension disturbances;
    uncurl_recurl
seed: 0
counts:
  train: 1
  dev: 1
  test: 1
executions:
- split: train
  index: 0
  profile: uncurl_recurl
  repeat: 0
  seed: 2968811710
  name: 000_uncurl_recurl
- split: dev
  index: 0
  profile: uncurl_recurl
  repeat: 0
  seed: 3964924996
  name: 000_uncurl_recurl
- split: test
  index: 0
  profile: uncurl_recurl
  repeat: 0
  seed: 3141116543
  name: 000_uncurl_recurl
