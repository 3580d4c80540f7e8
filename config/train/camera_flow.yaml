# The paper-size Flow (flow.yaml) for the physical protocol (Table VI): 20-Hz lab_session data
# through rendered frames -> camera_node. Only what the sampling rate and the recorded
# repeats change; the paper: "model sizes, prediction targets, and solver step counts follow
# the simulation comparison".
base: flow.yaml
name: camera_flow
data:
  align_commands_n: 1.0     # dev repeats grouped as spirob-evaluate --align-commands 1.0 groups the
                            # test split (onset-aligned repeats' commands differ by up to 0.26 N: the
                            # player's phase against the camera's frames)
physics:
  substeps: 12              # 50 ms / 12: the 60-Hz configs' integration step (16.7 ms / 4)
sampling:
  truncate: true            # the paper's physical protocol: source rejection-sampled within [-1, 1]
train:
  val_horizon: 100          # 5 s at 20 Hz
