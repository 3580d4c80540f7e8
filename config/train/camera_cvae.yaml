# The paper-size cvae baseline (cvae.yaml) for the physical protocol (Table VI), with the same
# 20-Hz changes as camera_flow.yaml; its source stays an untruncated Gaussian (the paper).
base: cvae.yaml
name: camera_cvae
data:
  align_commands_n: 1.0
physics:
  substeps: 12
train:
  val_horizon: 100
