# flow_ema_from_reference_select64.yaml with its stage-2 training rollouts sampled through the
# inference solver: 40 Euler steps per transition (the paper's, and the protocol's), where the
# paper-size configs use 4 for CPU time (issue 13: "the rollout solver is the inference solver";
# the other way round, sampling at 4, lost on dev: results/heldout_paper_size/solver_rule.md).
# Stage 1 is the parent's (the same seeds give the same stage-1 models); stage 2 took about 9 min
# a model (AMD EPYC, one thread), the whole training 13.6-21.6 min against the parent's 6.2-7.7.
# A trial, written before training (2026-12-24; rule in results/heldout_paper_size/rollout40_rule.md).
# Own test splits 16.65 +/- 0.79 (rho 0.5) / 16.72 +/- 0.45 mm (rho 0), held-out over evaluation
# seeds 0-2 15.59 +/- 0.31 / 16.29 +/- 1.10 (friction / actuation; the parent 15.86 / 15.79):
# taken on friction, not on actuation; nothing shipped changes.
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_rollout40
train:
  rollout_sample_steps: 40
