# The paper-size diffusion baseline (diffusion.yaml) for the physical protocol (Table VI), with the same
# 20-Hz changes as camera_flow.yaml; its source stays an untruncated Gaussian (the paper).
base: diffusion.yaml
name: camera_diffusion
data:
  align_commands_n: 1.0
physics:
  substeps: 12
train:
  val_horizon: 100
