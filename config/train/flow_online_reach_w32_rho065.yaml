# flow_online_reach_w32.yaml with its rollouts' sources correlated in time (sampling.source_correlation
# 0.65, an AR(1) process over the transitions, each draw still N(0, I)): the actuation file samples so
# since 2026-12-22 (chosen on the two selection splits, its members trained with independent
# sources); here the stage-2 rollouts (burn-in, scored window) and the dev selection sample as the
# node will, so the rollout Energy Score trains the model under the source it is sampled with.
base: flow_online_reach_w32.yaml
name: flow_online_reach_w32_rho065
sampling:
  source_correlation: 0.65
