# camera_flow with stage 1's flow-matching source drawn as its sampler draws it: truncated to
# [-1, 1] by rejection (train.fm_source: sampling). camera_flow learns the flow from N(0, I) and
# is sampled truncated, as the paper's physical protocol samples it; that reaches only the central
# part of the increments' distribution, and the curl's onset (its rare large increments) came out
# about 0.3 s late (results/README.md, "Table VI through the camera pipeline").
base: camera_flow.yaml
name: camera_flow_fm_truncated
train:
  fm_source: sampling
