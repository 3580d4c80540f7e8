# camera_flow.yaml with stage-2 rollouts that reach the full 5 s (as flow_reach.yaml at 60 Hz):
# before each window a rollout first samples up to train.rollout_burn_in transitions without
# gradient (drawn uniformly at every step), so windows 4, 8, 8 reach 4, 48 and 100 transitions
# (0.2, 2.4 and 5 s at 20 Hz). A trial against camera_flow.yaml, whose windows end 0.4 s after
# the measured history: camera_flow's rollouts start curling late.
base: camera_flow.yaml
name: camera_flow_reach
train:
  rollout_windows: [4, 8, 8]
  rollout_burn_in: [0, 40, 92]
