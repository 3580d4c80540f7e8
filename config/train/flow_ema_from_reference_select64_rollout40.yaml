# flow_ema_from_reference_select64.yaml with its stage-2 training rollouts sampled through the
# inference solver: 40 Euler steps per transition (the paper's, and the protocol's), where the
# paper-size configs use 4 for CPU time (issue 13: "the rollout solver is the inference solver";
# the other way round, sampling at 4, lost on dev: results/heldout_paper_size/solver_rule.md).
# Stage 1 is the parent's (the same seeds give the same stage-1 models); stage 2 costs about 10x.
# A trial, written before training (2026-12-24; rule in results/heldout_paper_size/rollout40_rule.md).
base: flow_ema_from_reference_select64.yaml
name: flow_ema_from_reference_select64_rollout40
train:
  rollout_sample_steps: 40
