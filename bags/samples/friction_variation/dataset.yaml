scenario:
  name: friction_variation
  profiles:
  - curl
  - curl_chirp
  duration_s: 2.0
  sample_rate_hz: 60.0
  substeps: 16
  q0_rad: 0.0
  settle_s: 0.25
  friction:
    joint_frictionloss_factor:
    - 0.25
    - 4.0
    joint_damping_factor:
    - 0.5
    - 2.0
    tendon_frictionloss_factor:
    - 0.25
    - 4.0
  disturbance: null
  description: friction and damping vary per execution and per link; curl and curl_chirp
seed: 0
counts:
  train: 1
  dev: 1
  test: 2
executions:
- split: train
  index: 0
  profile: curl
  repeat: 0
  seed: 2968811710
  name: 000_curl
- split: dev
  index: 0
  profile: curl
  repeat: 0
  seed: 3964924996
  name: 000_curl
- split: test
  index: 0
  profile: curl
  repeat: 0
  seed: 3141116543
  name: 000_curl
- split: test
  index: 1
  profile: curl_chirp
  repeat: 0
  seed: 1961547765
  name: 001_curl_chirp
