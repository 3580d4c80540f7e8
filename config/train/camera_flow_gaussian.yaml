# camera_flow.yaml trained and selected with an untruncated Gaussian source (stage-2 rollouts and
# dev selection sample as the node would without the paper's [-1, 1] truncation), a trial: scored
# with the truncated source too, camera_flow's checkpoints lose 4-12 mm to the truncation
# (results/README.md, Table VI).
base: camera_flow.yaml
name: camera_flow_gaussian
sampling:
  truncate: false
