# Paper-size CVAE baseline: the Flow config (flow.yaml: data, physics reference, encoders,
# sampling, training budget) with only the generative head replaced. Recognition q(w | z, c),
# conditional prior p(w | c) and a heteroscedastic decoder, each head_hidden wide with
# head_layers - 1 residual blocks, latent 16, sigmoid KL annealing, free bits 0.05 nat per
# latent dimension (models/heads/cvae.py); sampling.steps/solver do not apply (one pass).
# Width 280 makes the parameter count match the Flow's: 2,200,814 vs 2,201,751 (-0.04 %).
base: flow.yaml
name: cvae
model:
  type: cvae
  head_hidden: 280
  head_layers: 3
