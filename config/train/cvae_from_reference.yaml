# The paper-size CVAE (cvae.yaml) with the generated increment measured from the physics reference
# (model.increment_base: reference), the change that took the paper-size Flow to 18.35 / 16.66 mm
# (flow_ema_from_reference.yaml) and diffusion to 18.98 / 16.52 (diffusion_v_ema_from_reference.yaml):
# were it adopted, issue 13's comparison of the five asks that every generative baseline get it, and
# the CVAE had not. Written before training (2026-12-23): seeds 0-2 in both scenarios,
# results/seeds/run_seeds.sh's protocol on the own test splits (evaluation seed 0; the CVAE samples
# its latent once a transition, steps do not apply) and results/heldout_paper_size/run.sh's on the
# held-out splits, reported beside cvae.yaml (own 30.69 +/- 6.57 / 29.23 +/- 0.82 mm) and the two
# trials above; a trial, no table's CVAE row changes.
# Own test splits 19.50 +/- 1.19 / 18.45 +/- 1.76 mm (D 0.45-0.73), held-out 17.59 +/- 1.17 /
# 16.62 +/- 1.57.
base: cvae.yaml
name: cvae_from_reference
model:
  increment_base: reference
