# The held-out tables of results/README-tables.md (issue 13's final numbers), read by
#   .venv/bin/spirob-tables --results results results/seeds --heldout-tables results/heldout_tables.yaml
# Each row: a label and a glob of spirob-evaluate result folders relative to this file, with
# {scenario} and {seed} (each training seed of `seeds`; no `seeds`: one shipped file). The folders
# one training seed matches must hold exactly the evaluation (sampling) seeds of `eval_seeds`;
# their mean is that seed's figure, and the cell is the mean +/- sd over training seeds.
# The commands that wrote the folders are each folder's command.txt; where a row's recipe was
# chosen, and by which rule, is in results/README.md ("Issue 13: the trials behind the final numbers").
tables:
  - title: The paper's recipes, three training seeds
    note: >-
      The paper's configs (config/train/<name>.yaml) trained on seeds 0-2 and scored with the test
      protocol (K = 64, the mean 0.5-s history, 40 Euler / DDIM steps, evaluation seed 0;
      results/heldout_paper_size/paper_recipes.sh). Diffusion is the v-prediction head
      (diffusion_v.yaml): the paper's epsilon prediction is in Tables II-III above.
    rows:
      - label: Flow, full conditioning (flow.yaml)
        folders: heldout_paper_size/flow_s{seed}_{scenario}
        seeds: [0, 1, 2]
      - label: Flow without physics (flow_no_physics.yaml)
        folders: heldout_paper_size/flow_no_physics_s{seed}_{scenario}
        seeds: [0, 1, 2]
      - label: Flow, short history (flow_short_history.yaml)
        folders: heldout_paper_size/flow_short_history_s{seed}_{scenario}
        seeds: [0, 1, 2]
      - label: CVAE (cvae.yaml)
        folders: heldout_paper_size/cvae_s{seed}_{scenario}
        seeds: [0, 1, 2]
      - label: Diffusion, v-prediction (diffusion_v.yaml)
        folders: heldout_paper_size/diffusion_v_s{seed}_{scenario}
        seeds: [0, 1, 2]
      - label: Physics reference (deterministic)
        folders: heldout_physics_{scenario}

  - title: The best paper-size recipe of each type, three training seeds
    note: >-
      Increments generated from the physics reference, weight average, selection on dev with the test
      protocol (Flow), each type sampled with the source correlation and scale its rule chose on dev,
      projected onto the training split's joint range where its rule took it (the Flow and diffusion on
      both scenarios, the CVAE on actuation only); 40 velocity evaluations a transition (Euler 40, DDIM 40;
      the Flow on friction the midpoint solver at 20 steps, midpoint_rule.md), evaluation seeds 0-2
      (results/heldout_paper_size/solver_scores.sh, projection_limits.py).
    rows:
      - label: Flow (flow_ema_from_reference_select64.yaml, data limits; friction at midpoint 20)
        folders:
          friction_variation: heldout_paper_size/solver/flow_ema_from_reference_select64_datalimits_s{seed}_friction_variation_heldout_midpoint20_rho0.5*
          actuation_disturbance: heldout_paper_size/solver/flow_ema_from_reference_select64_datalimits_s{seed}_actuation_disturbance_heldout_steps40_scale1.1*
        seeds: [0, 1, 2]
        eval_seeds: [0, 1, 2]
      - label: Diffusion (diffusion_v_ema_from_reference.yaml, data limits)
        folders:
          friction_variation: heldout_paper_size/solver/diffusion_v_ema_from_reference_datalimits_s{seed}_friction_variation_heldout_steps40_rho0.65*
          actuation_disturbance: heldout_paper_size/solver/diffusion_v_ema_from_reference_datalimits_s{seed}_actuation_disturbance_heldout_steps40_scale1.2*
        seeds: [0, 1, 2]
        eval_seeds: [0, 1, 2]
      - label: CVAE (cvae_from_reference.yaml; data limits on actuation)
        folders:
          friction_variation: heldout_paper_size/solver/cvae_from_reference_s{seed}_friction_variation_heldout_steps40_rho0.8*
          actuation_disturbance: heldout_paper_size/solver/cvae_from_reference_datalimits_s{seed}_actuation_disturbance_heldout_steps40_rho0.5_scale1.1*
        seeds: [0, 1, 2]
        eval_seeds: [0, 1, 2]

  - title: The shipped online files
    note: >-
      The node's checkpoints (spirob_predictor/data/flow_online_<scenario>.pt, seed ensembles) at
      their own config["sampling"] (2 Euler steps; bf16 matmuls on this AVX512-BF16 host), K = 64,
      evaluation seeds 0-5 (results/heldout_seeds_flow_online/projection_limits,
      source_scale_online.sh).
    rows:
      - label: Online Flow, shipped file
        folders:
          friction_variation: heldout_seeds_flow_online/projection_limits/friction_variation_nominal_eval[0-5]_heldout_euler2
          actuation_disturbance: heldout_seeds_flow_online/source_scale/actuation_disturbance_scale0.8_eval[0-5]_heldout_euler2
        eval_seeds: [0, 1, 2, 3, 4, 5]

  - title: Table VI's models through the camera pipeline, three training seeds
    note: >-
      The physical protocol on the simulated robot seen through rendered frames (results/camera_run.sh):
      trained on lab_session data under hw_train_1..3, scored on 54 test repeats under the two held-out
      profiles hw_test_1..2 (generator seed 21) on valid markers, (0.556 mm)^2 covariance regularisation,
      RMSE per repeat, K = 64, 40 solver steps, evaluation seed 0; the Shape column is the marker RMSE.
      The paper's rows are Table VI above. The Flow samples its source truncated to [-1, 1] as the paper
      does; "untruncated" rows sample the same checkpoints from the whole Gaussian (not the paper's protocol).
    rows:
      - label: Flow (camera_flow.yaml)
        folders: {physical: "camera_flow{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Flow trained on the truncated source (camera_flow_fm_truncated.yaml)
        folders: {physical: "camera_flow_fm_truncated{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Flow, untruncated source
        folders: {physical: "camera_flow_untruncated{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Flow, reach (camera_flow_reach.yaml), untruncated source
        folders: {physical: "camera_flow_reach_untruncated{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: CVAE (camera_cvae.yaml)
        folders: {physical: "camera_cvae{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Diffusion, epsilon prediction (camera_diffusion.yaml)
        folders: {physical: "camera_diffusion{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Diffusion, v-prediction (camera_diffusion_v.yaml)
        folders: {physical: "camera_diffusion_v{seed_suffix}"}
        seeds: [0, 1, 2]
      - label: Physics reference (each Flow checkpoint's fit; seed 0's run predates the inputs' profile labels)
        folders: {physical: "camera_physics{seed_suffix}"}
        seeds: [1, 2]
