# camera_diffusion with v-prediction (Salimans & Ho 2022) in place of epsilon prediction: its
# clean-sample estimate does not divide by sqrt(alpha_bar), which the cosine schedule takes to
# ~5e-4 at t = T, so the network's error near t = T is not amplified into x0 (the epsilon
# baseline's one-step samples spread about 10x wider than the Flow's on the camera data).
base: camera_diffusion.yaml
name: camera_diffusion_v
model:
  diffusion_prediction: v
