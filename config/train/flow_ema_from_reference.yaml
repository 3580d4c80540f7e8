# The paper-size Flow's weight-average trial (flow_ema.yaml) with the generated increment measured
# from the physics reference (model.increment_base: reference; see
# flow_online_reach_w32_from_reference.yaml, where it removed the online actuation seeds' failures,
# held-out singles 15.93 +/- 1.26 mm against 24.26 +/- 9.73). Not the paper's eq. 9, so a trial: it
# asks whether the same change lowers the paper-size Flow's 5-s ES and seed spread (issue 13:
# "the paper-size Flow with the lowest 5-s ES of the five models, sd 2 mm or less"). Written
# before training (2026-12-23): seeds 0-2 in both scenarios, results/seeds/run_seeds.sh's protocol
# on the own test splits (Euler 40, evaluation seed 0) and results/heldout_paper_size/run.sh's on
# the held-out splits, reported beside flow_ema.yaml (own 25.54 +/- 5.14 / 32.64 +/- 1.69 mm,
# held-out 25.61 +/- 5.23 / 32.16 +/- 1.02) and the CVAE (own 30.69 +/- 6.57 / 29.23 +/- 0.82);
# it changes no table's Flow row (those stay the paper's method).
# Own test splits 18.35 +/- 2.21 / 16.66 +/- 0.50 mm, held-out 16.60 +/- 1.76 / 16.14 +/- 1.24
# (friction / actuation; results/seeds/summary.md, results/heldout_paper_size/).
base: flow_ema.yaml
name: flow_ema_from_reference
model:
  increment_base: reference
