# The paper-size diffusion baseline (diffusion.yaml) with v-prediction (Salimans & Ho 2022) in
# place of epsilon prediction; everything else, including the minutes, unchanged. Epsilon
# prediction's clean-sample estimate divides the network's error by sqrt(alpha_bar), ~5e-4 at
# t = T under the cosine schedule; on the camera data its few-step DDIM samples of a robot at
# rest spread 70x wider than the measured increments, and its rollouts drift within a second
# (results/README.md). v's estimate does not divide.
base: diffusion.yaml
name: diffusion_v
model:
  diffusion_prediction: v
