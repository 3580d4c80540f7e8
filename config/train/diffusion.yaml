# Paper-size conditional diffusion baseline: the Flow config (flow.yaml) with only the
# generative head replaced. The Flow's network (same parameter count) is the noise predictor
# eps(z_t, t | c): DDPM epsilon training, cosine schedule over 100 timesteps; deterministic
# DDIM sampling with sampling.steps = 40 steps at inference (the paper's count; inside
# training, rollout_sample_steps and val_sample_steps as for the Flow), x0 clipped to the
# training targets' range (models/heads/diffusion.py). sampling.solver does not apply.
base: flow.yaml
name: diffusion
model:
  type: diffusion
