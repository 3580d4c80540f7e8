# flow_ema_from_reference_select64.yaml with stage-2 windows extended to 16 and 32 transitions (0.53 s)
# and the projection onto the training split's joint range in training as at inference. A probe
# (2026-12-25; results/heldout_paper_size/w32_probe_rule.md): the paper-size Flow and diffusion release
# the curled robot when the size of their draws says, not the command alone (early with the trained
# source, late with it scaled to 0.5), while the online files, trained with 32-transition windows,
# release at the same time at any source scale.
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_w32
model:
  projection_limits: data
train:
  rollout_windows: [4, 4, 8, 8, 16, 32]
