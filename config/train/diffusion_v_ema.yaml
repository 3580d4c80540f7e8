# v diffusion (diffusion_v.yaml) on flow_ema.yaml's schedule: the weight average (time constant
# two epochs, restarted at stage 2), four H = 4 then two H = 8 stage-2 epochs, dev selection at
# the test's 40 DDIM steps. Issue 13 asks for the same minutes for every model: this is the
# diffusion baseline with what flow_ema adds to flow.yaml, nothing else.
base: diffusion_v.yaml
name: diffusion_v_ema
train:
  ema_epochs: 2.0
  rollout_windows: [4, 4, 4, 4, 8, 8]
  val_sample_steps: 40
