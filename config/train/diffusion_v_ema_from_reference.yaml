# v diffusion on flow_ema's schedule (diffusion_v_ema.yaml) with the generated increment measured
# from the physics reference (model.increment_base: reference), the change that took the
# paper-size Flow to 18.35 / 16.66 mm (flow_ema_from_reference.yaml): issue 13's "diffusion
# within 1.3x of Flow, tuned fairly" asks that diffusion get it too before the two are compared.
# Written before training (2026-12-23): seeds 0-2 in both scenarios, results/seeds/run_seeds.sh's
# protocol on the own test splits (40 DDIM steps, evaluation seed 0) and
# results/heldout_paper_size/run.sh's on the held-out splits, reported beside diffusion_v_ema.yaml
# (own 29.33 +/- 15.61 / 38.51 +/- 5.28 mm) and flow_ema_from_reference.yaml; a trial, no table's
# diffusion row changes.
# Own test splits 18.98 +/- 3.34 / 16.52 +/- 0.41 mm, held-out 16.39 +/- 2.11 / 15.68 +/- 0.35.
base: diffusion_v_ema.yaml
name: diffusion_v_ema_from_reference
model:
  increment_base: reference
