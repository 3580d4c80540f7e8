# diffusion_v_ema_from_reference_trained_data_limits.yaml with its stage-2 rollouts extended progressively to the full 5 s
# by the burn-in of diffusion_v_ema_from_reference_reach.yaml (each stage-2 epoch's rollouts first sample up to
# b transitions without gradient, then train their window from wherever the model's own rollout got;
# windows end at most 4, 64, 124, 184, 248 and 300 transitions after the history). The burn-in trial
# of 2026-12-24 (reach_rule.md) ran with the nominal projection limits, whose clip released the curled
# start at the first transition of every burned-in rollout; here the rollouts project as the models
# are sampled. A trial, written before training (2026-12-25; rule in
# results/heldout_paper_size/reach_trained_data_limits_rule.md).
base: diffusion_v_ema_from_reference_trained_data_limits.yaml
name: diffusion_v_ema_from_reference_reach_trained_data_limits
train:
  rollout_burn_in: [0, 60, 120, 180, 240, 292]
