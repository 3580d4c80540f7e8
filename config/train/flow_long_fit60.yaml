# flow_long with the physics reference fitted on 1-s open-loop windows (60 steps) instead of 10:
# on actuation_disturbance the 10-step fit gives a reference whose 5-s rollout is 187 mm off
# (ES), the 60-step fit 105 mm (one-step 0.28 mm instead of 0.19 mm). Only the fit differs.
base: flow_long.yaml
name: flow_long_fit60
physics:
  fit_window_steps: 60
  fit_transitions: 12000    # 200 windows of 60 steps
